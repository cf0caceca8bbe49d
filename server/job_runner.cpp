#include "server/job_runner.h"

#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <new>
#include <string>

#include "engine/jobs/registry.h"
#include "server/store.h"
#include "server/store_context.h"

namespace reorient {
namespace {

void on_stop_signal(int) { RunDirContext::request_stop(); }

/// The failure message, naming the server's memory limit when an allocation failed under one.
std::string failure_message(const std::exception& e) {
  std::string msg = e.what();
  struct rlimit r {};
  const bool limited = ::getrlimit(RLIMIT_AS, &r) == 0 && r.rlim_cur != RLIM_INFINITY;
  const bool alloc = dynamic_cast<const std::bad_alloc*>(&e) != nullptr ||
                     msg.find("alloc") != std::string::npos;
  if (limited && alloc)
    msg = "out of memory: " + msg + " (the server limits a job to " +
          std::to_string(static_cast<unsigned long long>(r.rlim_cur >> 20)) +
          " MiB of address space: the job's limits.memory_mb or --job-memory)";
  return msg;
}

}  // namespace

int run_job_process(std::int64_t job_id, const std::filesystem::path& data_dir) {
  using store::State;
  if (!std::filesystem::exists(data_dir / "reorient.db")) {
    std::fprintf(stderr, "reorient: no job store in %s\n", data_dir.c_str());
    return 2;
  }
  store::Store db(data_dir);
  auto job = db.job(job_id);
  if (!job) {
    std::fprintf(stderr, "reorient: no job %lld in %s\n", static_cast<long long>(job_id),
                 data_dir.c_str());
    return 2;
  }
  if (job->state != State::kRunning) {
    std::fprintf(stderr, "reorient: job %lld is %s; only the server starts jobs (POST /api/jobs)\n",
                 static_cast<long long>(job_id), enum_name(job->state));
    return 2;
  }
  db.set_pid(job_id, ::getpid());
  std::signal(SIGTERM, on_stop_signal);
  std::signal(SIGINT, on_stop_signal);

  JobSpec spec;
  try {
    spec = builtin_registry().validate(job->spec());
  } catch (const std::exception& e) {
    store::Finish f;
    f.state = State::kFailed;
    f.error = std::string("stored spec is no longer valid: ") + e.what();
    f.exit_status = 2;
    db.finish(job_id, {State::kRunning}, f);
    std::fprintf(stderr, "reorient: %s\n", f.error->c_str());
    return 2;
  }
  const JobKind* kind = builtin_registry().find(spec.kind);
  std::fprintf(stderr, "reorient: job %lld (%s) attempt %lld, pid %d%s%s\n",
               static_cast<long long>(job_id), spec.kind.c_str(),
               static_cast<long long>(job->attempt), static_cast<int>(::getpid()),
               job->resume_from ? ", resuming from " : "",
               job->resume_from ? job->resume_from->c_str() : "");
  std::fflush(stderr);

  StoreRunContext ctx(db, *job, spec);
  try {
    kind->run(spec.config, ctx);
  } catch (const std::exception& e) {
    const std::string msg = failure_message(e);
    std::fprintf(stderr, "reorient: job failed: %s\n", msg.c_str());
    std::fflush(stderr);
    ctx.finish(State::kFailed, msg, 1);
    return 1;
  }
  const bool stopped = ctx.should_stop();
  ctx.finish(stopped ? State::kCancelled : State::kSucceeded, "", stopped ? 1 : 0);
  std::fprintf(stderr, "reorient: job %lld %s\n", static_cast<long long>(job_id),
               stopped ? "cancelled" : "succeeded");
  return stopped ? 1 : 0;
}

}  // namespace reorient
