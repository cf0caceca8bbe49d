// Job processes as the scheduler starts them (server/process.h): their own process group from
// the moment spawn returns, default signal handlers, and a cancel sent at once reaching the job
// and never the server's own handlers.
#include "server/process.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

namespace reorient {
namespace {

namespace fs = std::filesystem;

volatile sig_atomic_t g_parent_handler_ran = 0;
void parent_handler(int) { g_parent_handler_ran = 1; }

fs::path fake_job(const fs::path& dir, const std::string& body) {
  const fs::path exe = dir / "fake_job.sh";
  std::ofstream(exe) << "#!/bin/sh\n" << body << "\n";
  fs::permissions(exe, fs::perms::owner_all);
  return exe;
}

int wait_for(pid_t pid) {
  int st = 0;
  for (int i = 0; i < 500; ++i) {  // at most 10 s
    if (::waitpid(pid, &st, WNOHANG) == pid) return st;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &st, 0);
  ADD_FAILURE() << "the job process did not end";
  return st;
}

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("reorient_process_" + std::to_string(getpid()));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

TEST(JobProcess, HasItsOwnGroupWhenSpawnReturnsAndASigtermRightAwayEndsOnlyIt) {
  TempDir d;
  const fs::path exe = fake_job(d.path, "echo \"$@\"; exec sleep 30");
  struct sigaction sa {}, old_term {};
  sa.sa_handler = parent_handler;
  ::sigaction(SIGTERM, &sa, &old_term);
  // A cancel the scheduler sends the instant the job is started, many times over: without the
  // signals blocked across fork, some of these ran the parent's handler in the child.
  for (int i = 0; i < 50; ++i) {
    const pid_t pid = spawn_job_process(exe, 7, d.path, d.path / "log.txt");
    ASSERT_GT(pid, 0);
    EXPECT_EQ(::getpgid(pid), pid) << "the job's process group does not exist yet";
    ASSERT_EQ(::kill(-pid, SIGTERM), 0);
    const int st = wait_for(pid);
    EXPECT_TRUE(WIFSIGNALED(st) && WTERMSIG(st) == SIGTERM) << "wait status " << st;
  }
  ::sigaction(SIGTERM, &old_term, nullptr);
  EXPECT_EQ(g_parent_handler_ran, 0) << "the SIGTERM meant for a job reached this process";
}

TEST(JobProcess, WritesToItsLogAndGetsTheJobArguments) {
  TempDir d;
  const fs::path exe = fake_job(d.path, "echo \"$@\"; echo oops >&2; exit 3");
  const pid_t pid = spawn_job_process(exe, 42, d.path, d.path / "run" / "log.txt");
  const int st = wait_for(pid);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 3);
  const std::string tail = log_tail(d.path / "run" / "log.txt");
  EXPECT_NE(tail.find("run --job 42 --data " + fs::absolute(d.path).string()), std::string::npos)
      << tail;
  EXPECT_NE(tail.find("oops"), std::string::npos) << tail;
}

TEST(JobProcess, AMissingExecutableExitsWith127AndSaysSoInTheLog) {
  TempDir d;
  const pid_t pid = spawn_job_process(d.path / "no_such_binary", 1, d.path, d.path / "log.txt");
  const int st = wait_for(pid);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 127);
  EXPECT_NE(log_tail(d.path / "log.txt").find("cannot execute"), std::string::npos);
}

}  // namespace
}  // namespace reorient
