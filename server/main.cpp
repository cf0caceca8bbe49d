#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "engine/core/alloc.h"
#include "server/cli.h"

namespace {

// OpenMP threads (torch's intra-op pool) wait for each other at the end of every parallel
// region. libgomp's default is to spin there; when another process holds one of the cores (a
// build, a second job), the spinning thread burns its core waiting for a thread that is not
// scheduled: measured on the 2-core machine, a small-encoder training job beside a compile
// spent 71 % of its cycles spinning in libgomp and ran at 30 pairs/s, against 92 pairs/s with
// OMP_WAIT_POLICY=PASSIVE (sleep at once). libgomp reads the variable when it is loaded, before
// main, so the process re-executes itself once with it set. A user's own setting is kept.
void default_omp_wait_policy(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") != nullptr) return;
  setenv("OMP_WAIT_POLICY", "PASSIVE", 1);
  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return;  // no /proc: run on with the default policy
  self[n] = '\0';
  execv(self, argv);
  std::fprintf(stderr, "reorient: could not re-execute with OMP_WAIT_POLICY=PASSIVE (%s)\n",
               std::strerror(errno));
}

}  // namespace

int main(int argc, char** argv) {
  default_omp_wait_policy(argv);
  // Every reorient process may train or run a model: keep freed memory instead of faulting it
  // back in every step (engine/core/alloc.h).
  // REORIENT_STOCK_MALLOC=1 keeps glibc's defaults (for benchmarks that compare both).
  if (!std::getenv("REORIENT_STOCK_MALLOC")) reorient::tune_allocator_for_training();
  return reorient::cli::main(argc, argv);
}
