// Job processes: start `reorient run --job ID --data DIR` detached from the server (own process
// group, stdout/stderr appended to the job's log.txt, no inherited descriptors), recognise one
// after a server restart, and read the tail of its log.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <string>

#include "engine/jobs/registry.h"

namespace reorient {

/// This executable (/proc/self/exe).
std::filesystem::path self_executable();

/// What a job runs under (engine/jobs/registry.h JobLimits, 0: no limit). Memory is the
/// process's address space (RLIMIT_AS: a larger allocation fails inside the job, which then
/// fails with its message); disk is what its run directory may hold (the scheduler measures
/// it) and the size of any one file it writes (RLIMIT_FSIZE); wall time is enforced by the
/// scheduler. The server's values (--job-wall, --job-memory, --job-disk) are maxima; a job's
/// own "limits" may only lower them.
struct EffectiveLimits {
  JobLimits limits;
  /// Where each value came from, for messages: "limits.wall_s" (the job's) or "--job-wall".
  std::string wall_from, memory_from, disk_from;
};

/// Each of the job's own limits where it set one, else the server's.
EffectiveLimits effective_limits(const JobLimits& server, const JobLimits& job);

/// Throws ConfigError with one problem per job limit above the server's maximum
/// ("limits.wall_s": "60 s is above the server's maximum of 30 s (--job-wall)").
void check_job_limits(const JobLimits& server, const JobLimits& job);

/// Starts the job process under `limits`; returns its pid. Throws std::runtime_error when fork
/// or the log file fail (an exec failure shows as exit status 127 with the reason in the log).
pid_t spawn_job_process(const std::filesystem::path& exe, std::int64_t job_id,
                        const std::filesystem::path& data_dir,
                        const std::filesystem::path& log_path, const JobLimits& limits = {});

/// Bytes of the regular files under `dir` (symlinks not followed); 0 when it is unreadable.
std::uint64_t directory_bytes(const std::filesystem::path& dir);

/// True when `pid` is alive (not a zombie) and its command line is `... run --job <id> ...`.
bool is_job_process(pid_t pid, std::int64_t job_id);

/// The last lines of a log file (at most max_lines and max_bytes), "" when unreadable.
std::string log_tail(const std::filesystem::path& path, std::size_t max_lines = 40,
                     std::size_t max_bytes = 8192);

}  // namespace reorient
