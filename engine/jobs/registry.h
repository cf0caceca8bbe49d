// The job-kind registry: name -> config schema + defaults + run(). The CLI and the server list
// and run kinds only through it, so a new kind appears everywhere once it is registered.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/run_context.h"

namespace reorient {

struct JobKind {
  std::string name;         ///< "encoder.train"
  std::string description;  ///< one line
  /// JSON schema of the config (with defaults).
  std::function<json()> schema;
  /// The config's defaults (required fields at their empty value).
  std::function<json()> defaults;
  /// Resolved config: defaults filled in. Throws ConfigError with a `config.`-prefixed path.
  std::function<json(const json& config)> resolve;
  /// Runs the job on a resolved config. Throws RunError (or anything) on failure.
  std::function<void(const json& config, RunContext& ctx)> run;
  /// Kinds that take commands while they run (an interactive session): validates one control
  /// body and returns it normalised; throws ConfigError naming the member. Null: no controls
  /// (POST /api/jobs/{id}/controls answers 409).
  std::function<json(const json& body)> control;
};

/// What one job may use; 0 = nothing of its own (the server's maximum applies). The server
/// enforces them: `reorient serve --job-wall/--job-memory/--job-disk` are maxima that a job's
/// "limits" may lower, never raise (server/process.h). `reorient run` does not apply them.
struct JobLimits {
  double wall_s = 0;           ///< wall time, s: then stopped like a cancel
  std::int64_t memory_mb = 0;  ///< address space, MiB: a larger allocation fails the job
  std::int64_t disk_mb = 0;    ///< what its run directory (and any one file) may hold, MiB
  bool any() const { return wall_s > 0 || memory_mb > 0 || disk_mb > 0; }

  template <class V>
  void visit(V& v) {
    v("wall_s", wall_s, "wall-time limit (s), 0 = the server's", Rule().ge(0).le(365.0 * 86400));
    v("memory_mb", memory_mb, "address-space limit (MiB), 0 = the server's",
      Rule().ge(0).le(1 << 24));
    v("disk_mb", disk_mb, "run-directory limit (MiB), 0 = the server's", Rule().ge(0).le(1 << 30));
  }
};

/// A validated job: kind + resolved config (+ optional user label and limits).
struct JobSpec {
  std::string kind;
  json config;
  std::string name;
  JobLimits limits;
  json to_json() const;
};

class JobRegistry {
 public:
  /// Registers a kind whose config is the struct C and whose engine is
  /// `void run(const C&, RunContext&)`.
  template <class C>
  void add(std::string name, std::string description,
           std::function<void(const C&, RunContext&)> run) {
    JobKind k;
    k.name = name;
    k.description = std::move(description);
    k.schema = [] { return config::schema<C>(); };
    k.defaults = [] { return config::to_json(C{}); };
    k.resolve = [](const json& j) { return config::to_json(config::parse<C>(j, "config")); };
    k.run = [run](const json& j, RunContext& ctx) { run(config::parse<C>(j, "config"), ctx); };
    add_kind(std::move(k));
  }
  void add_kind(JobKind kind);
  /// Lets an added kind take controls (JobKind::control). Throws std::logic_error for an
  /// unknown kind.
  void set_control(const std::string& name, std::function<json(const json& body)> control);

  const JobKind* find(const std::string& name) const;
  std::vector<std::string> names() const;

  /// Validates a spec document {"kind": ..., "config": {...}, "name": ...}. Throws ConfigError
  /// naming the field (`kind`, `config.optimizer.lr`, ...).
  JobSpec validate(const json& spec) const;

  /// Every kind with its description, schema and defaults (what `reorient kinds` prints).
  json describe() const;

 private:
  std::map<std::string, JobKind> kinds_;
};

/// The registry with every built-in kind of this build.
const JobRegistry& builtin_registry();

}  // namespace reorient
