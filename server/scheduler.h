// The scheduler: one process per job, at most `max_jobs` at once, FIFO beyond. The queue lives in
// the store (state `queued`, ordered by queue time), so it survives restarts.
//
// States: queued -> running -> succeeded | failed | cancelled | interrupted.
//  * cancel: the API sets cancel_requested; the scheduler sends SIGTERM to the job's process
//    group, then SIGKILL after the grace period. The job process checkpoints, records
//    `cancelled` itself; a killed one is recorded `cancelled` by the scheduler.
//  * a job process that dies without recording its result is `failed` with its exit status /
//    signal and the tail of its log.
//  * limits (Options::limits, lowered per job by the spec's "limits"): past its wall time a job is stopped like a cancel (SIGTERM, the
//    grace period, SIGKILL); past its disk limit it is killed at once; either way it ends
//    `failed` with the limit named. The memory limit acts inside the job (allocations fail).
//  * restart: jobs the store has `running` are re-attached when their recorded pid is alive and
//    is that job's process (/proc/<pid>/cmdline); their end is detected by pid liveness and the
//    state the job process writes. Otherwise they become `interrupted` (resumable).
#pragma once

#include <sys/types.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "server/process.h"
#include "server/store.h"

namespace reorient {

class Scheduler {
 public:
  struct Options {
    std::filesystem::path executable;  ///< the `reorient` binary to start jobs with
    int max_jobs = 1;
    double grace_s = 10.0;  ///< SIGTERM -> SIGKILL delay on cancel
    std::chrono::milliseconds tick{100};
    JobLimits limits;       ///< the most each job process may use (server/process.h)
  };

  /// `on_change` is called (from the scheduler thread) after the scheduler wrote events.
  Scheduler(store::Store& store, Options options, std::function<void()> on_change);
  ~Scheduler();
  Scheduler(const Scheduler&) = delete;
  Scheduler& operator=(const Scheduler&) = delete;

  /// Re-attaches or interrupts the jobs left `running`, then starts the scheduling thread.
  void start();
  /// Stops the thread; running job processes keep running (a restarted server re-attaches).
  void stop();
  /// Look at the queue and the cancel requests now rather than at the next tick.
  void wake();

  /// {"max_jobs", "running", "reattached"}: for /api/health.
  json status();

 private:
  struct Child {
    pid_t pid = 0;
    bool own = true;  ///< our child (waitpid) or re-attached after a restart (pid liveness)
    std::optional<std::chrono::steady_clock::time_point> term_sent;
    bool killed = false;
    std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();
    std::chrono::steady_clock::time_point disk_checked = started;
    std::string limit;  ///< the limit it passed (set when the scheduler stops it), else empty
    EffectiveLimits limits;  ///< what it runs under: its spec's "limits" within the server's
  };

  /// The limits of job `id` from its stored spec (the server's where it has none of its own).
  EffectiveLimits limits_of(std::int64_t id);

  void recover();
  void loop();
  void tick();
  void reap();
  void enforce_cancels();
  void enforce_limits();
  void start_queued();
  void on_exit(std::int64_t id, const Child& c, std::optional<int> wait_status);

  store::Store& store_;
  Options options_;
  std::function<void()> on_change_;
  std::mutex mu_;  // guards children_ (status()) and the wake flag
  std::condition_variable cv_;
  bool wake_ = false, stop_ = false;
  std::map<std::int64_t, Child> children_;
  std::thread thread_;
};

}  // namespace reorient
