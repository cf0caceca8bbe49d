#include "server/rank_launcher.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <thread>

#include "engine/core/error.h"
#include "engine/learn/free_port.h"

namespace reorient::cli {
namespace {

volatile sig_atomic_t g_forward = 0;
void on_launcher_signal(int sig) { g_forward = sig; }

std::string self_exe() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw RunError("--nproc: cannot find this executable: " + ec.message());
  return p.string();
}

}  // namespace

std::string rank_out(const std::string& out, int rank) {
  return rank == 0 ? out : (std::filesystem::path(out) / ("rank" + std::to_string(rank))).string();
}

int launch_ranks(int nproc, const std::vector<std::string>& args, const std::string& out) {
  const std::string exe = self_exe();
  const int port = learn::free_loopback_port();
  std::vector<pid_t> pids(static_cast<std::size_t>(nproc), -1);
  struct sigaction sa {};
  sa.sa_handler = on_launcher_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::fprintf(stderr, "reorient: %d ranks on 127.0.0.1:%d; rank 0 writes %s, rank k %s/rank<k>\n",
               nproc, port, out.c_str(), out.c_str());
  for (int r = 0; r < nproc; ++r) {
    std::string log;
    if (r > 0) {
      std::filesystem::create_directories(rank_out(out, r));
      log = rank_out(out, r) + "/stderr.log";
    }
    const pid_t pid = ::fork();
    if (pid < 0) throw RunError(std::string("--nproc: fork: ") + std::strerror(errno));
    if (pid == 0) {
      setenv("RANK", std::to_string(r).c_str(), 1);
      setenv("LOCAL_RANK", std::to_string(r).c_str(), 1);
      setenv("WORLD_SIZE", std::to_string(nproc).c_str(), 1);
      setenv("MASTER_ADDR", "127.0.0.1", 1);
      setenv("MASTER_PORT", std::to_string(port).c_str(), 1);
      if (!log.empty()) {
        const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) ::dup2(fd, STDERR_FILENO), ::dup2(fd, STDOUT_FILENO), ::close(fd);
      }
      std::vector<char*> argv{const_cast<char*>(exe.c_str())};
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(exe.c_str(), argv.data());
      std::fprintf(stderr, "reorient: rank %d: exec %s: %s\n", r, exe.c_str(), std::strerror(errno));
      ::_exit(127);
    }
    pids[static_cast<std::size_t>(r)] = pid;
  }
  int running = nproc, status_out = 0, failed_rank = -1;
  auto stop_all = [&](int sig) {
    for (const pid_t p : pids)
      if (p > 0) ::kill(p, sig);
  };
  auto deadline = std::chrono::steady_clock::time_point::max();
  while (running > 0) {
    if (g_forward) {
      stop_all(g_forward);
      g_forward = 0;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      stop_all(SIGKILL);
      deadline = std::chrono::steady_clock::time_point::max();
    }
    int st = 0;
    const pid_t p = ::waitpid(-1, &st, WNOHANG);
    if (p <= 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      continue;
    }
    for (int r = 0; r < nproc; ++r) {
      if (pids[static_cast<std::size_t>(r)] != p) continue;
      pids[static_cast<std::size_t>(r)] = -1;
      --running;
      const int code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      if (code != 0 && failed_rank < 0) {
        failed_rank = r;
        status_out = code;
        std::fprintf(stderr, "reorient: rank %d %s %d%s; stopping the other ranks\n", r,
                     WIFEXITED(st) ? "exited with status" : "was killed by signal",
                     WIFEXITED(st) ? code : WTERMSIG(st),
                     r > 0 ? (" (its log: " + rank_out(out, r) + "/stderr.log)").c_str() : "");
        stop_all(SIGTERM);
        deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      }
    }
  }
  signal(SIGINT, SIG_DFL);
  signal(SIGTERM, SIG_DFL);
  return status_out;
}

}  // namespace reorient::cli
