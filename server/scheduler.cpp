#include "server/scheduler.h"

#include <signal.h>
#include <sys/wait.h>

#include <cstdio>
#include <string>
#include <vector>

#include "server/process.h"

namespace reorient {

using store::Finish;
using store::State;

namespace {
/// Sends `sig` to the job's process group, or to the process when the group is gone.
void signal_job(pid_t pid, int sig) {
  if (::kill(-pid, sig) != 0) ::kill(pid, sig);
}
}  // namespace

Scheduler::Scheduler(store::Store& store, Options options, std::function<void()> on_change)
    : store_(store), options_(std::move(options)), on_change_(std::move(on_change)) {}

Scheduler::~Scheduler() { stop(); }

void Scheduler::start() {
  recover();
  thread_ = std::thread([this] { loop(); });
}

void Scheduler::stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void Scheduler::wake() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    wake_ = true;
  }
  cv_.notify_all();
}

json Scheduler::status() {
  std::lock_guard<std::mutex> lock(mu_);
  int reattached = 0;
  for (const auto& [id, c] : children_) reattached += c.own ? 0 : 1;
  return {
      {"max_jobs", options_.max_jobs}, {"running", children_.size()}, {"reattached", reattached}};
}

void Scheduler::recover() {
  bool changed = false;
  for (const auto& job : store_.jobs_in_state(State::kRunning)) {
    if (job.pid && is_job_process(static_cast<pid_t>(*job.pid), job.id)) {
      Child c;
      c.pid = static_cast<pid_t>(*job.pid);
      c.own = false;
      c.limits = limits_of(job.id);
      std::lock_guard<std::mutex> lock(mu_);
      children_[job.id] = c;
      std::fprintf(stderr, "reorient: re-attached job %lld (pid %lld)\n",
                   static_cast<long long>(job.id), static_cast<long long>(*job.pid));
      continue;
    }
    Finish f;
    f.state = State::kInterrupted;
    f.error =
        "the job process was gone when the server started; resume it with "
        "POST /api/jobs/" +
        std::to_string(job.id) + "/resume";
    f.log_tail = log_tail(store_.run_dir(job.id) / "log.txt");
    changed |= store_.finish(job.id, {State::kRunning}, f);
  }
  if (changed && on_change_) on_change_();
}

void Scheduler::loop() {
  while (true) {
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait_for(lock, options_.tick, [&] { return stop_ || wake_; });
      if (stop_) return;
      wake_ = false;
    }
    try {
      tick();
    } catch (const std::exception& e) {
      // A busy or failing store: keep the children and try again at the next tick.
      std::fprintf(stderr, "reorient: scheduler: %s\n", e.what());
    }
  }
}

void Scheduler::tick() {
  reap();
  enforce_limits();
  enforce_cancels();
  start_queued();
}

EffectiveLimits Scheduler::limits_of(std::int64_t id) {
  JobLimits own;
  try {
    if (auto job = store_.job(id)) {
      const json spec = job->spec();
      if (auto it = spec.find("limits"); it != spec.end() && it->is_object())
        own = config::parse<JobLimits>(*it, "limits");
    }
  } catch (const std::exception& e) {  // validated at submission: only a damaged store
    std::fprintf(stderr, "reorient: scheduler: job %lld: %s (the server's limits apply)\n",
                 static_cast<long long>(id), e.what());
  }
  return effective_limits(options_.limits, own);
}

void Scheduler::enforce_limits() {
  const auto now = std::chrono::steady_clock::now();
  const auto grace = std::chrono::duration<double>(options_.grace_s);
  std::vector<std::int64_t> measure;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& [id, c] : children_) {
      const JobLimits& lim = c.limits.limits;
      if (!c.limit.empty()) {  // being stopped: SIGKILL once the grace period is over
        if (!c.killed && c.term_sent && now - *c.term_sent >= grace) {
          signal_job(c.pid, SIGKILL);
          c.killed = true;
        }
        continue;
      }
      if (lim.wall_s > 0 && now - c.started >= std::chrono::duration<double>(lim.wall_s)) {
        char buf[96];
        std::snprintf(buf, sizeof buf, "wall-time limit of %g s (%s)", lim.wall_s,
                      c.limits.wall_from.c_str());
        c.limit = buf;
        signal_job(c.pid, SIGTERM);
        c.term_sent = now;
      } else if (lim.disk_mb > 0 && now - c.disk_checked >= std::chrono::milliseconds(500)) {
        c.disk_checked = now;
        measure.push_back(id);
      }
    }
  }
  for (const auto id : measure) {
    const std::uint64_t bytes = directory_bytes(store_.run_dir(id));
    std::lock_guard<std::mutex> lock(mu_);
    auto it = children_.find(id);
    if (it == children_.end() || !it->second.limit.empty()) continue;
    Child& c = it->second;
    const std::int64_t mb = c.limits.limits.disk_mb;
    if (bytes <= (static_cast<std::uint64_t>(mb) << 20)) continue;
    c.limit = "disk limit of " + std::to_string(mb) + " MiB (" + c.limits.disk_from +
              "): its run directory held " + std::to_string(bytes >> 20) + " MiB";
    signal_job(c.pid, SIGKILL);
    c.killed = true;
  }
}

void Scheduler::reap() {
  std::vector<std::pair<std::int64_t, Child>> exited;
  std::vector<std::optional<int>> statuses;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto it = children_.begin(); it != children_.end();) {
      const Child& c = it->second;
      std::optional<int> status;
      bool gone = false;
      if (c.own) {
        int st = 0;
        const pid_t r = ::waitpid(c.pid, &st, WNOHANG);
        if (r == c.pid) {
          gone = true;
          status = st;
        } else if (r < 0 && errno == ECHILD) {
          gone = true;
        }
      } else {
        gone = !is_job_process(c.pid, it->first);
      }
      if (gone) {
        exited.emplace_back(it->first, c);
        statuses.push_back(status);
        it = children_.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (std::size_t i = 0; i < exited.size(); ++i)
    on_exit(exited[i].first, exited[i].second, statuses[i]);
  if (!exited.empty() && on_change_) on_change_();
}

void Scheduler::on_exit(std::int64_t id, const Child& c, std::optional<int> wait_status) {
  Finish f;
  if (wait_status) {
    if (WIFEXITED(*wait_status)) f.exit_status = WEXITSTATUS(*wait_status);
    if (WIFSIGNALED(*wait_status)) f.signal = WTERMSIG(*wait_status);
  }
  auto job = store_.job(id);
  if (!job) return;  // deleted meanwhile
  const auto tail = log_tail(store_.run_dir(id) / "log.txt");
  if (!c.limit.empty() && job->state != State::kSucceeded && job->state != State::kFailed) {
    // Stopped by the scheduler: failed, naming the limit (the job may have recorded its own
    // cooperative stop as `cancelled`).
    f.state = State::kFailed;
    f.error = "stopped by the server: the job passed its " + c.limit;
    f.log_tail = tail;
    store_.finish(id, {State::kRunning, State::kCancelled}, f);
    return;
  }
  if (job->state != State::kRunning) {
    // The job process recorded its result; add what only the parent knows.
    if (job->state == State::kFailed) f.log_tail = tail;
    store_.record_exit(id, f);
    return;
  }
  if (job->cancel_requested) {
    f.state = State::kCancelled;
    if (c.killed)
      f.error = "killed after the " + std::to_string(options_.grace_s) + " s grace period";
  } else if (!c.own) {
    f.state = State::kInterrupted;
    f.error = "the re-attached job process ended without recording a result";
    f.log_tail = tail;
  } else {
    f.state = State::kFailed;
    f.log_tail = tail;
    if (f.signal && *f.signal == SIGXFSZ && c.limits.limits.disk_mb > 0)
      f.error = "stopped: the job wrote a file past the disk limit of " +
                std::to_string(c.limits.limits.disk_mb) + " MiB (" + c.limits.disk_from + ")";
    else if (f.signal)
      f.error = "job process killed by signal " + std::to_string(*f.signal) + " (" +
                strsignal(*f.signal) + ")";
    else if (f.exit_status)
      f.error = "job process exited with status " + std::to_string(*f.exit_status) +
                " without recording a result";
    else
      f.error = "job process ended without recording a result";
  }
  store_.finish(id, {State::kRunning}, f);
}

void Scheduler::enforce_cancels() {
  std::vector<std::int64_t> ids;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& [id, c] : children_) ids.push_back(id);
  }
  if (ids.empty()) return;
  const auto now = std::chrono::steady_clock::now();
  const auto grace = std::chrono::duration<double>(options_.grace_s);
  for (auto id : ids) {
    auto job = store_.job(id);
    if (!job || !job->cancel_requested || job->state != State::kRunning) continue;
    std::lock_guard<std::mutex> lock(mu_);
    auto it = children_.find(id);
    if (it == children_.end()) continue;
    Child& c = it->second;
    if (!c.term_sent) {
      signal_job(c.pid, SIGTERM);
      c.term_sent = now;
    } else if (!c.killed && now - *c.term_sent >= grace) {
      signal_job(c.pid, SIGKILL);
      c.killed = true;
    }
  }
}

void Scheduler::start_queued() {
  int free_slots;
  {
    std::lock_guard<std::mutex> lock(mu_);
    free_slots = options_.max_jobs - static_cast<int>(children_.size());
  }
  if (free_slots <= 0) return;
  bool changed = false;
  for (auto id : store_.queued_jobs(free_slots)) {
    if (!store_.mark_running(id)) continue;  // cancelled meanwhile
    changed = true;
    try {
      Child c;
      c.limits = limits_of(id);
      c.pid = spawn_job_process(options_.executable, id, store_.data_dir(),
                                store_.run_dir(id) / "log.txt", c.limits.limits);
      store_.set_pid(id, c.pid);
      std::lock_guard<std::mutex> lock(mu_);
      children_[id] = c;
    } catch (const std::exception& e) {
      Finish f;
      f.state = State::kFailed;
      f.error = std::string("cannot start the job process: ") + e.what();
      store_.finish(id, {State::kRunning}, f);
    }
  }
  if (changed && on_change_) on_change_();
}

}  // namespace reorient
