// The RunContext of the tests: keeps everything a job reports in memory, in order, under a
// scratch folder that it empties on construction.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engine/core/run_context.h"

namespace reorient::test {

class MemoryContext : public RunContext {
 public:
  struct Metric {
    std::int64_t step;
    std::string name;
    double value;
  };

  /// `dir` is removed and created again; artifacts go to dir/artifacts_subdir (default: dir).
  explicit MemoryContext(std::filesystem::path dir, std::string artifacts_subdir = "")
      : dir_(std::move(dir)), artifacts_(artifacts_subdir.empty() ? dir_ : dir_ / artifacts_subdir) {
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(artifacts_);
  }

  void metric(std::int64_t step, std::string_view name, double value) override {
    metrics.push_back({step, std::string(name), value});
  }
  void progress(double fraction, std::string_view message) override {
    progress_values.push_back(fraction);
    progress_messages.emplace_back(message);
  }
  void log(std::string_view line) override { logs.emplace_back(line); }
  void snapshot(const Snapshot& s) override { snapshots.push_back(s); }
  void artifact(const std::string& relative) override { artifacts.push_back(relative); }
  void summary(const json& s) override { summary_json = s; }
  bool should_stop() const override { return stop && stop(*this); }
  std::filesystem::path artifacts_dir() const override { return artifacts_; }
  std::optional<std::filesystem::path> resume_from() const override { return resume; }
  std::vector<json> take_controls() override {
    return controls ? controls(*this) : std::vector<json>{};
  }

  std::filesystem::path root() const { return dir_; }
  /// (step, value) of every report of metric `name`, in order.
  std::vector<std::pair<std::int64_t, double>> series(const std::string& name) const {
    std::vector<std::pair<std::int64_t, double>> out;
    for (const auto& m : metrics)
      if (m.name == name) out.emplace_back(m.step, m.value);
    return out;
  }
  /// The value of `name` at `step` (NaN when not reported).
  double value(std::int64_t step, const std::string& name) const {
    for (const auto& m : metrics)
      if (m.step == step && m.name == name) return m.value;
    return std::nan("");
  }
  bool has_metric(const std::string& name) const { return !series(name).empty(); }
  bool logged(const std::string& what) const {
    for (const auto& l : logs)
      if (l.find(what) != std::string::npos) return true;
    return false;
  }
  bool has_artifact(const std::string& relative) const {
    for (const auto& a : artifacts)
      if (a == relative) return true;
    return false;
  }

  std::vector<Metric> metrics;
  std::vector<double> progress_values;
  std::vector<std::string> progress_messages, logs, artifacts;
  std::vector<Snapshot> snapshots;
  json summary_json;
  std::optional<std::filesystem::path> resume;
  /// should_stop() asks this (never stops when empty).
  std::function<bool(const MemoryContext&)> stop;
  /// take_controls() returns what this gives at each call (none when empty).
  std::function<std::vector<json>(MemoryContext&)> controls;

 private:
  std::filesystem::path dir_, artifacts_;
};

}  // namespace reorient::test
