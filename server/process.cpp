#include "server/process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <vector>

#include "engine/core/error.h"

namespace reorient {
namespace {

// Between fork and exec only async-signal-safe calls are allowed: everything is prepared
// before fork, the child only rewires descriptors and signals.
void close_from(int first) {
#ifdef SYS_close_range
  if (::syscall(SYS_close_range, first, ~0U, 0) == 0) return;
#endif
  const long max = ::sysconf(_SC_OPEN_MAX);
  for (long fd = first; fd < (max > 0 ? max : 65536); ++fd) ::close(static_cast<int>(fd));
}

}  // namespace

std::filesystem::path self_executable() {
  std::error_code ec;
  auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot resolve /proc/self/exe: " + ec.message());
  return p;
}

pid_t spawn_job_process(const std::filesystem::path& exe, std::int64_t job_id,
                        const std::filesystem::path& data_dir,
                        const std::filesystem::path& log_path, const JobLimits& limits) {
  std::filesystem::create_directories(log_path.parent_path());
  const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0)
    throw std::runtime_error("cannot open " + log_path.string() + ": " + std::strerror(errno));
  const int null_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  const std::string exe_s = exe.string(), id_s = std::to_string(job_id);
  const std::string data_s = std::filesystem::absolute(data_dir).string();
  std::vector<const char*> argv = {exe_s.c_str(), "run",          "--job", id_s.c_str(),
                                   "--data",      data_s.c_str(), nullptr};
  const char* exec_failed = "reorient: cannot execute the job process\n";

  // Every signal stays blocked from before fork until the child has reset its handlers: a
  // SIGTERM (a cancel) arriving in between would otherwise run the server's own handler in the
  // child, and that handler shuts down the listening socket the child shares with the server
  // (seen in CI: a job cancelled right after it started took the server down with it).
  sigset_t all, previous;
  sigfillset(&all);
  ::pthread_sigmask(SIG_BLOCK, &all, &previous);
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::pthread_sigmask(SIG_SETMASK, &previous, nullptr);
    ::close(log_fd);
    if (null_fd >= 0) ::close(null_fd);
    throw std::runtime_error(std::string("fork failed: ") + std::strerror(err));
  }
  if (pid == 0) {
    ::setpgid(0, 0);  // a Ctrl-C on the server's terminal does not reach the job
    if (null_fd >= 0) ::dup2(null_fd, STDIN_FILENO);
    ::dup2(log_fd, STDOUT_FILENO);
    ::dup2(log_fd, STDERR_FILENO);
    close_from(3);
    struct sigaction sa;
    std::memset(&sa, 0, sizeof sa);
    sa.sa_handler = SIG_DFL;
    for (int sig = 1; sig < NSIG; ++sig) ::sigaction(sig, &sa, nullptr);  // EINVAL for KILL/STOP
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    if (limits.memory_mb > 0) {
      const rlim_t bytes = static_cast<rlim_t>(limits.memory_mb) << 20;
      const struct rlimit r = {bytes, bytes};
      ::setrlimit(RLIMIT_AS, &r);
    }
    if (limits.disk_mb > 0) {
      const rlim_t bytes = static_cast<rlim_t>(limits.disk_mb) << 20;
      const struct rlimit r = {bytes, bytes};
      ::setrlimit(RLIMIT_FSIZE, &r);
    }
    ::execv(argv[0], const_cast<char* const*>(argv.data()));
    ssize_t ignored = ::write(STDERR_FILENO, exec_failed, std::strlen(exec_failed));
    (void)ignored;
    ::_exit(127);
  }
  // Also from the parent, so the group exists when this returns: a cancel sent at once goes to
  // kill(-pid). EACCES (the child has already exec'd, after its own setpgid) is fine.
  ::setpgid(pid, pid);
  ::pthread_sigmask(SIG_SETMASK, &previous, nullptr);
  ::close(log_fd);
  if (null_fd >= 0) ::close(null_fd);
  return pid;
}

std::uint64_t directory_bytes(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  std::uint64_t total = 0;
  fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    std::error_code e2;
    if (it->is_regular_file(e2) && !it->is_symlink(e2)) {
      const auto n = it->file_size(e2);
      if (!e2) total += n;
    }
  }
  return total;
}

bool is_job_process(pid_t pid, std::int64_t job_id) {
  if (pid <= 0) return false;
  if (::kill(pid, 0) != 0 && errno == ESRCH) return false;
  const std::string proc = "/proc/" + std::to_string(pid);
  {
    std::ifstream stat(proc + "/stat");
    std::string content((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
    const auto close_paren = content.rfind(')');
    if (close_paren == std::string::npos || close_paren + 2 >= content.size()) return false;
    if (content[close_paren + 2] == 'Z' || content[close_paren + 2] == 'X') return false;
  }
  std::ifstream cmd(proc + "/cmdline", std::ios::binary);
  std::vector<std::string> args;
  std::string arg;
  while (std::getline(cmd, arg, '\0')) args.push_back(arg);
  bool is_run = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "run") is_run = true;
    if (is_run && args[i] == "--job" && i + 1 < args.size() &&
        args[i + 1] == std::to_string(job_id))
      return true;
  }
  return false;
}

std::string log_tail(const std::filesystem::path& path, std::size_t max_lines,
                     std::size_t max_bytes) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return "";
  const std::streamoff size = in.tellg();
  const std::streamoff start = size > static_cast<std::streamoff>(max_bytes)
                                   ? size - static_cast<std::streamoff>(max_bytes)
                                   : 0;
  in.seekg(start);
  std::string buf(static_cast<std::size_t>(size - start), '\0');
  in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
  if (start > 0) {
    const auto nl = buf.find('\n');
    buf = nl == std::string::npos ? "" : buf.substr(nl + 1);
  }
  std::size_t lines = 0, pos = buf.size();
  if (pos > 0 && buf[pos - 1] == '\n') --pos;
  while (pos > 0) {
    if (buf[pos - 1] == '\n' && ++lines >= max_lines) break;
    --pos;
  }
  return buf.substr(pos);
}

EffectiveLimits effective_limits(const JobLimits& server, const JobLimits& job) {
  EffectiveLimits e;
  e.limits = server;
  e.wall_from = "--job-wall";
  e.memory_from = "--job-memory";
  e.disk_from = "--job-disk";
  if (job.wall_s > 0 && (server.wall_s <= 0 || job.wall_s < server.wall_s)) {
    e.limits.wall_s = job.wall_s;
    e.wall_from = "limits.wall_s";
  }
  if (job.memory_mb > 0 && (server.memory_mb <= 0 || job.memory_mb < server.memory_mb)) {
    e.limits.memory_mb = job.memory_mb;
    e.memory_from = "limits.memory_mb";
  }
  if (job.disk_mb > 0 && (server.disk_mb <= 0 || job.disk_mb < server.disk_mb)) {
    e.limits.disk_mb = job.disk_mb;
    e.disk_from = "limits.disk_mb";
  }
  return e;
}

void check_job_limits(const JobLimits& server, const JobLimits& job) {
  std::vector<ConfigError::Problem> problems;
  auto above = [&](const char* field, double mine, double max, const char* unit, const char* flag) {
    if (max <= 0 || mine <= max) return;
    char buf[200];
    std::snprintf(buf, sizeof buf, "%g %s is above the server's maximum of %g %s (%s)", mine,
                  unit, max, unit, flag);
    problems.push_back({field, buf});
  };
  above("limits.wall_s", job.wall_s, server.wall_s, "s", "--job-wall");
  above("limits.memory_mb", static_cast<double>(job.memory_mb),
        static_cast<double>(server.memory_mb), "MiB", "--job-memory");
  above("limits.disk_mb", static_cast<double>(job.disk_mb), static_cast<double>(server.disk_mb),
        "MiB", "--job-disk");
  if (!problems.empty()) throw ConfigError(std::move(problems));
}

}  // namespace reorient
