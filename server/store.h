// The job store: one SQLite database (WAL) in the data directory, shared by the server and the
// job processes it starts.
//
//   DATA/reorient.db        jobs, events (metrics, progress, state, snapshot, artifact, log),
//                           metric series, snapshot index, artifact index
//   DATA/runs/<id>/         the job's run directory (spec.json, metrics.csv, summary.json,
//                           log.txt, artifacts/), snapshot payloads under snapshots/
//
// Every change of a job's state is one transaction that also appends a `state` event, so a
// reader that sees a terminal state has also seen every event before it. Event ids are the
// rows' ids: strictly increasing in commit order, which is what SSE resumption relies on.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/jobs/registry.h"
#include "server/sqlite.h"

namespace reorient::store {

namespace fs = std::filesystem;

/// A job's state. The names (the API's "state" values, the jobs table's state column) are
/// declared once, here: enum_name(s), find_enum<State>(name) and enum_name_join<State>()
/// ("queued, running, ...") convert (engine/core/config.h).
enum class State { kQueued, kRunning, kSucceeded, kFailed, kCancelled, kInterrupted };
REORIENT_ENUM_NAMES(State, {State::kQueued, "queued"}, {State::kRunning, "running"},
                    {State::kSucceeded, "succeeded"}, {State::kFailed, "failed"},
                    {State::kCancelled, "cancelled"}, {State::kInterrupted, "interrupted"})
bool is_terminal(State s);

// --- what cancel, resume and delete may do, by the job's state ------------------------------
enum class Action { kCancel, kResume, kDelete };
REORIENT_ENUM_NAMES(Action, {Action::kCancel, "cancel"}, {Action::kResume, "resume"},
                    {Action::kDelete, "delete"})

/// What an action does to a job in one state.
enum class Effect {
  kRefuse,         ///< not allowed: a conflict, refusal_message() says why
  kFinish,         ///< the job ends now in `to` (a queued job cancelled before it ran)
  kRequestCancel,  ///< a running job is asked to stop; it stays running until it does
  kRequeue,        ///< queued again (`to`) as the next attempt, from its last checkpoint
  kRemove,         ///< the job's rows and run directory are deleted
};

struct Transition {
  Effect effect = Effect::kRefuse;
  State to = State::kQueued;  ///< the state afterwards (kRefuse: unchanged, kRemove: the last)
};

/// The one table of which action is allowed from which state (store.cpp): the store's
/// request_cancel / resume / delete_job and the handlers' conflict messages both read it.
Transition transition(Action a, State from);
/// Why `a` is refused for job `id` in state `from`: the API's 409 detail, e.g.
/// "job 7 already ended (succeeded)".
std::string refusal_message(Action a, std::int64_t id, State from);

/// Seconds since the Unix epoch.
double now();

struct Progress {
  double fraction = 0;
  std::string message;
  std::optional<double> eta_s;
};

struct Job {
  std::int64_t id = 0;
  std::string kind, name;
  State state = State::kQueued;
  double created_at = 0;
  double queued_at = 0;
  std::optional<double> started_at, finished_at;
  std::optional<std::int64_t> pid;
  std::optional<std::int64_t> exit_status, signal;
  std::optional<std::string> error, log_tail;
  Progress progress;
  std::int64_t attempt = 0;  ///< 0 for the first run, +1 per resume
  std::optional<std::string> resume_from, checkpoint;
  bool cancel_requested = false;
  std::string spec_json = "{}";     ///< the resolved spec {"kind", "name"?, "config"}, as stored
  std::string summary_json = "{}";  ///< summary.json of the last attempt, as stored
  json spec() const { return json::parse(spec_json); }
  json summary() const { return json::parse(summary_json); }
  /// The API's job record (what GET /api/jobs/{id} returns, without "metrics").
  std::string to_json_text() const;
  json to_json() const;
};

struct JobFilter {
  std::optional<State> state;
  std::optional<std::string> kind;
  int limit = 100;
  int offset = 0;
};

struct Event {
  std::int64_t id = 0;
  std::int64_t job_id = 0;
  std::string type;  ///< metric, progress, state, snapshot, artifact, log
  double time = 0;
  json data;  ///< for metrics: {"step", "name", "value", "wall_time"}
};

struct Metric {
  std::int64_t id = 0;
  std::int64_t step = 0;
  std::string name;
  double value = 0;
  double wall_time = 0;
};

struct MetricQuery {
  std::optional<std::string> name;
  std::optional<std::int64_t> since_step;  ///< rows with step > since_step
  std::int64_t after_id = 0;               ///< paging cursor: rows with id > after_id
  int limit = 10000;
};

struct Series {
  std::string name;
  std::int64_t count = 0, last_step = 0;
  double last_value = 0;
};

struct SnapshotInfo {
  std::int64_t id = 0, job_id = 0, step = 0, size = 0;
  std::string kind, name, mime;
  std::string path;  ///< relative to the run directory
  double time = 0;
  /// {"sid", "kind", "name", "step", "mime", "size", "time"}: the snapshot event's data and,
  /// with the payload's URL the handlers add, an entry of GET /api/jobs/{id}/snapshots.
  json to_json() const;
};

struct ArtifactInfo {
  std::string path;  ///< relative to artifacts/
  std::int64_t size = 0;
  double time = 0;
};

/// What a job process (or the scheduler) records when a job ends.
struct Finish {
  State state = State::kSucceeded;
  std::optional<std::string> error;
  std::optional<std::int64_t> exit_status, signal;
  std::optional<std::string> log_tail;
  std::optional<json> summary;
};

struct IdempotencyConflict : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class CancelOutcome { kNotFound, kCancelledQueued, kRequested, kAlreadyRequested, kTerminal };
enum class ResumeOutcome { kNotFound, kQueued, kNotResumable };
enum class DeleteOutcome { kNotFound, kDeleted, kNotTerminal };

// --- row-level helpers that run inside a caller's transaction (store.cpp, job_writer.cpp) ----
std::int64_t insert_event(Db& db, std::int64_t job_id, const std::string& type, double time,
                          const json& data);
std::int64_t insert_metric(Db& db, std::int64_t job_id, std::int64_t step, const std::string& name,
                           double value, double time);
/// Updates the job's state when it is currently one of `from`, appends the state event; false
/// when the job was not in one of those states.
bool apply_finish(Db& db, std::int64_t job_id, std::initializer_list<State> from, const Finish& f);

class Store {
 public:
  /// Opens (creating) DATA/reorient.db and the schema. Throws StoreError.
  explicit Store(fs::path data_dir);
  ~Store();

  const fs::path& data_dir() const { return data_dir_; }
  fs::path run_dir(std::int64_t id) const;

  /// A pooled connection, returned on destruction.
  class Lease {
   public:
    Lease(Store* s, std::unique_ptr<Db> db) : store_(s), db_(std::move(db)) {}
    ~Lease();
    Lease(Lease&&) = default;
    Db& operator*() { return *db_; }
    Db* operator->() { return db_.get(); }

   private:
    Store* store_;
    std::unique_ptr<Db> db_;
  };
  Lease conn();

  // --- jobs -------------------------------------------------------------------------------
  struct Created {
    std::int64_t id;
    bool created;  ///< false: an earlier request with the same Idempotency-Key
  };
  /// Throws IdempotencyConflict when `idem_key` was used with another body.
  Created create_job(const JobSpec& spec, const std::optional<std::string>& idem_key,
                     const std::string& body_hash);
  std::optional<Job> job(std::int64_t id);
  /// Just the state (cheap: what SSE streams poll).
  std::optional<State> job_state(std::int64_t id);
  std::vector<Job> list_jobs(const JobFilter& f, std::int64_t* total);
  /// Oldest queued jobs first (FIFO by queue time).
  std::vector<std::int64_t> queued_jobs(int limit);
  std::vector<Job> jobs_in_state(State s);

  /// queued -> running (attempt's start time set, pid cleared); false if it was not queued.
  bool mark_running(std::int64_t id);
  void set_pid(std::int64_t id, std::int64_t pid);
  bool finish(std::int64_t id, std::initializer_list<State> from, const Finish& f);
  /// For a job that already ended: fill exit status / log tail when still unset.
  void record_exit(std::int64_t id, const Finish& f);
  CancelOutcome request_cancel(std::int64_t id, State* state);
  ResumeOutcome resume(std::int64_t id, State* state);
  DeleteOutcome delete_job(std::int64_t id, State* state);

  // --- controls of interactive jobs (POST /api/jobs/{id}/controls) -------------------------
  /// The job's control token (the first one set is kept: a replayed submission gets it back).
  void set_control_token(std::int64_t id, const std::string& token);
  std::optional<std::string> control_token(std::int64_t id);
  /// Appends a validated control; returns its id (increasing in commit order).
  std::int64_t add_control(std::int64_t id, const json& body);
  struct Control {
    std::int64_t id = 0;
    json body;  ///< discarded (a JSON null) if the stored text no longer parses
  };
  /// The job's controls with id > after_id, oldest first.
  std::vector<Control> controls_after(std::int64_t id, std::int64_t after_id, int limit);

  // --- events, metrics, snapshots, artifacts (store_events.cpp) ---------------------------
  /// Events with id > after_id in id order; `types` empty: every type.
  std::vector<Event> events_after(std::int64_t job_id, std::int64_t after_id, int limit,
                                  const std::vector<std::string>& types = {});
  std::vector<Metric> metrics(std::int64_t job_id, const MetricQuery& q);
  std::vector<Series> series(std::int64_t job_id);
  std::optional<SnapshotInfo> snapshot(std::int64_t job_id, std::int64_t sid);
  /// The newest snapshot of a kind ("cloud", "frame", "plot"), optionally of one name.
  std::optional<SnapshotInfo> latest_snapshot(std::int64_t job_id, const std::string& kind,
                                              const std::optional<std::string>& name);
  std::vector<SnapshotInfo> snapshots(std::int64_t job_id, const std::optional<std::string>& kind,
                                      int limit);
  std::vector<ArtifactInfo> artifacts(std::int64_t job_id);
  /// Appends an event written by the server itself (not by a job process).
  std::int64_t append_event(std::int64_t job_id, const std::string& type, const json& data);

 private:
  void create_schema();
  fs::path data_dir_, db_path_;
  std::mutex pool_mu_;
  std::vector<std::unique_ptr<Db>> idle_;
};

}  // namespace reorient::store
