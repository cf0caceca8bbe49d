// The command-line RunContext: a run directory and a progress bar.
//
//   DIR/spec.json      the resolved spec (defaults filled in), written before the job starts
//   DIR/metrics.csv    step,name,value,wall_time   (wall_time: seconds since the Unix epoch)
//   DIR/summary.json   the job's final figures (+ status, elapsed_s, error on failure)
//   DIR/log.txt        the job's log lines
//   DIR/artifacts/     checkpoints, PLY, PNG, JSON; artifacts/snapshots/<name>.<ext> keeps the
//                      latest snapshot of each name
#pragma once

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>

#include "engine/core/run_context.h"
#include "engine/jobs/registry.h"

namespace reorient {

class RunDirContext : public RunContext {
 public:
  struct Options {
    bool progress_bar = false;  ///< draw a bar on stderr (set when stderr is a terminal)
    bool echo_log = true;       ///< copy log lines to stderr
    std::optional<std::filesystem::path> resume_from;
  };

  /// Creates DIR (and DIR/artifacts) and writes DIR/spec.json. Throws std::runtime_error naming
  /// the directory when it cannot be created.
  RunDirContext(std::filesystem::path dir, const JobSpec& spec, Options options);
  ~RunDirContext() override;

  void metric(std::int64_t step, std::string_view name, double value) override;
  void progress(double fraction, std::string_view message) override;
  void log(std::string_view line) override;
  void snapshot(const Snapshot& snap) override;
  void artifact(const std::string& relative_path) override;
  void summary(const json& figures) override;
  bool should_stop() const override;
  std::filesystem::path artifacts_dir() const override { return dir_ / "artifacts"; }
  std::optional<std::filesystem::path> resume_from() const override { return options_.resume_from; }

  /// Writes summary.json with status "succeeded" / "failed" / "cancelled" (+ error).
  void finish(const std::string& status, const std::string& error = "");

  /// Requests a stop (what SIGINT/SIGTERM do through the CLI's signal handler).
  static void request_stop();
  static void reset_stop();

  const std::filesystem::path& dir() const { return dir_; }
  const json& figures() const { return figures_; }

 private:
  void draw_bar(bool final);

  std::filesystem::path dir_;
  Options options_;
  std::mutex mu_;
  std::FILE* metrics_ = nullptr;
  std::FILE* log_ = nullptr;
  json figures_ = json::object();
  double fraction_ = 0.0;
  std::string message_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  static std::atomic<bool> stop_requested_;
};

}  // namespace reorient
