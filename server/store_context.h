// The server's RunContext backend, used by the job process (`reorient run --job ID --data DIR`).
// It is the command-line backend (RunDirContext: DIR/runs/<id>/spec.json, metrics.csv,
// summary.json, log.txt, artifacts/) plus the store (JobWriter: metrics, events, snapshots and
// the artifact index in SQLite), so a server job leaves the same run directory as `reorient run`.
//
// Checkpoint convention: an engine writes its checkpoints under artifacts/checkpoints/ (the
// newest as artifacts/checkpoints/latest.<ext>, written atomically) and announces each with
// ctx.artifact("checkpoints/..."). The store keeps the newest announced checkpoint per job;
// POST /api/jobs/{id}/resume re-runs the job with resume_from() = that file.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>

#include "engine/jobs/run_dir.h"
#include "server/job_writer.h"
#include "server/store.h"

namespace reorient {

class StoreRunContext : public RunContext {
 public:
  StoreRunContext(store::Store& store, const store::Job& job, const JobSpec& spec);

  void metric(std::int64_t step, std::string_view name, double value) override;
  void progress(double fraction, std::string_view message) override;
  void log(std::string_view line) override;
  void snapshot(const Snapshot& snap) override;
  void artifact(const std::string& relative_path) override;
  void summary(const json& figures) override;
  bool should_stop() const override;
  /// The job's controls from the store (POST /api/jobs/{id}/controls), each once.
  std::vector<json> take_controls() override;
  std::filesystem::path artifacts_dir() const override { return dir_.artifacts_dir(); }
  std::optional<std::filesystem::path> resume_from() const override { return resume_from_; }

  /// Writes summary.json and commits the final state ("succeeded" / "failed" / "cancelled")
  /// with everything still buffered. False when the store no longer had the job running.
  bool finish(store::State state, const std::string& error, int exit_status);

 private:
  store::Store& store_;
  std::int64_t job_id_;
  std::int64_t attempt_;
  std::optional<std::filesystem::path> resume_from_;
  RunDirContext dir_;
  store::JobWriter writer_;
  std::chrono::steady_clock::time_point start_;
  std::int64_t snapshot_seq_ = 0;
  std::int64_t last_control_ = 0;  ///< id of the last control taken
};

}  // namespace reorient
