// What an engine sees of the world while it runs a job. Engines never know whether they run
// from the command line (run directory + progress bar) or under the server (store + SSE):
// both are RunContext backends.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/core/config.h"

namespace reorient {

/// A picture or a point cloud a job publishes for people (dashboard, run directory).
struct Snapshot {
  enum class Kind { kCloud, kFrame, kPlot };
  Kind kind = Kind::kCloud;
  std::string name;          ///< e.g. "train_pair", "camera_front"
  std::int64_t step = 0;
  std::string mime;          ///< "application/x-reorient-cloud", "image/png", "image/jpeg"
  std::string bytes;         ///< encoded payload (see engine/core/cloud_codec.h for clouds)
};

class RunContext {
 public:
  virtual ~RunContext() = default;

  /// One scalar of the job's learning curves.
  virtual void metric(std::int64_t step, std::string_view name, double value) = 0;
  /// Overall progress in [0, 1] and a short status line ("epoch 3/40 loss 0.21").
  virtual void progress(double fraction, std::string_view message) = 0;
  /// A line for the job's log.
  virtual void log(std::string_view line) = 0;
  /// Publish a snapshot (the latest per name is what viewers show).
  virtual void snapshot(const Snapshot& snap) = 0;
  /// Announce a file the engine wrote under artifacts_dir() (relative path).
  virtual void artifact(const std::string& relative_path) = 0;
  /// Final figures of the job (summary.json).
  virtual void summary(const json& figures) = 0;
  /// True once the job was asked to stop (cancel / SIGTERM): checkpoint and return.
  virtual bool should_stop() const = 0;

  /// Where engines write files (checkpoints, PLY, PNG, JSON). Exists.
  virtual std::filesystem::path artifacts_dir() const = 0;
  /// Set when the job resumes: the checkpoint to continue from.
  virtual std::optional<std::filesystem::path> resume_from() const { return std::nullopt; }
  /// Commands sent to the running job since the last call, oldest first, each returned once:
  /// {"id": n, "control": {...}} with the body as the kind's control parser normalised it
  /// (JobKind::control; the server validates before storing, the engine parses again). Only
  /// kinds that take controls (an interactive session) call it; backends without a channel
  /// return none.
  virtual std::vector<json> take_controls() { return {}; }
};

/// An encoded image that is both a file of the job and a snapshot for viewers: writes `bytes`
/// to artifacts_dir()/relative_path (atomically, parent folders created), announces the artifact
/// and publishes the same bytes as a snapshot named after the file (its path without the
/// extension). `mime` is "image/png" or "image/jpeg".
void publish_image(RunContext& ctx, Snapshot::Kind kind, const std::string& relative_path,
                   std::string bytes, std::int64_t step = 0,
                   const std::string& mime = "image/png");

}  // namespace reorient
