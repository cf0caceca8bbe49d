// `reorient run SPEC --nproc N`: N local ranks of one data-parallel run
// (engine/learn/collective.h), the way torchrun starts them: each child is this binary with the
// same arguments (less --nproc) and torchrun's variables RANK, LOCAL_RANK, WORLD_SIZE,
// MASTER_ADDR=127.0.0.1 and a free MASTER_PORT. Rank 0 writes the run directory; rank k > 0
// writes DIR/rank<k>/ (its log, its own figures), its stderr going to DIR/rank<k>/stderr.log.
// SIGINT/SIGTERM are passed on to every rank (each checkpoints and stops at the same iteration).
// A rank that fails takes the run down: the others get SIGTERM, then SIGKILL after 10 s, and the
// launcher exits with the failed rank's status, naming it.
#pragma once

#include <string>
#include <vector>

namespace reorient::cli {

/// Runs `args` (argv without the program, --nproc removed, --out resolved) as `nproc` ranks of
/// this executable and waits for them. Returns the exit status (0 when every rank succeeded).
int launch_ranks(int nproc, const std::vector<std::string>& args, const std::string& out);

/// Rank k's run directory for a run whose rank 0 writes `out` (k = 0: `out`).
std::string rank_out(const std::string& out, int rank);

}  // namespace reorient::cli
