#include "server/store.h"

#include <chrono>
#include <stdexcept>
#include <system_error>

namespace reorient::store {
namespace {

constexpr int kSchemaVersion = 1;
constexpr std::size_t kMaxIdleConnections = 16;

const char* kSchema = R"SQL(
CREATE TABLE IF NOT EXISTS jobs(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  kind TEXT NOT NULL,
  name TEXT NOT NULL DEFAULT '',
  spec TEXT NOT NULL,
  state TEXT NOT NULL,
  created_at REAL NOT NULL,
  queued_at REAL NOT NULL,
  started_at REAL,
  finished_at REAL,
  pid INTEGER,
  exit_status INTEGER,
  signal INTEGER,
  error TEXT,
  log_tail TEXT,
  progress REAL NOT NULL DEFAULT 0,
  message TEXT NOT NULL DEFAULT '',
  eta_s REAL,
  attempt INTEGER NOT NULL DEFAULT 0,
  resume_from TEXT,
  checkpoint TEXT,
  cancel_requested INTEGER NOT NULL DEFAULT 0,
  summary TEXT,
  idem_key TEXT UNIQUE,
  idem_hash TEXT);
CREATE INDEX IF NOT EXISTS jobs_state ON jobs(state, queued_at, id);
CREATE TABLE IF NOT EXISTS events(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  type TEXT NOT NULL,
  time REAL NOT NULL,
  step INTEGER,
  name TEXT,
  value REAL,
  data TEXT);
CREATE INDEX IF NOT EXISTS events_job ON events(job_id, id);
CREATE INDEX IF NOT EXISTS events_metric ON events(job_id, name, id) WHERE type = 'metric';
CREATE TABLE IF NOT EXISTS metric_series(
  job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  name TEXT NOT NULL,
  count INTEGER NOT NULL,
  last_step INTEGER NOT NULL,
  last_value REAL NOT NULL,
  PRIMARY KEY(job_id, name)) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS snapshots(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  kind TEXT NOT NULL,
  name TEXT NOT NULL,
  step INTEGER NOT NULL,
  mime TEXT NOT NULL,
  path TEXT NOT NULL,
  size INTEGER NOT NULL,
  time REAL NOT NULL);
CREATE INDEX IF NOT EXISTS snapshots_job ON snapshots(job_id, kind, id);
CREATE TABLE IF NOT EXISTS artifacts(
  job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  path TEXT NOT NULL,
  size INTEGER NOT NULL,
  time REAL NOT NULL,
  PRIMARY KEY(job_id, path)) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS control_tokens(
  job_id INTEGER PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
  token TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS controls(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  time REAL NOT NULL,
  body TEXT NOT NULL);
CREATE INDEX IF NOT EXISTS controls_job ON controls(job_id, id);
)SQL";

// --- the jobs table's columns -----------------------------------------------------------
// One row per column of `jobs` that a Job holds: its SQL name, how it is read into the Job and,
// for those that are a field of the API's job record, the JSON key and how the value is
// written. The table's order is the record's field order; the SELECT list and the row reader
// follow it. (idem_key / idem_hash are only ever read by create_job.)

void read_value(const Stmt& s, int i, std::int64_t* v) { *v = s.i64(i); }
void read_value(const Stmt& s, int i, double* v) { *v = s.f64(i); }
void read_value(const Stmt& s, int i, bool* v) { *v = s.i64(i) != 0; }
void read_value(const Stmt& s, int i, std::string* v) { *v = s.text(i); }
void read_value(const Stmt& s, int i, std::optional<std::int64_t>* v) { *v = s.opt_i64(i); }
void read_value(const Stmt& s, int i, std::optional<double>* v) { *v = s.opt_f64(i); }
void read_value(const Stmt& s, int i, std::optional<std::string>* v) { *v = s.opt_text(i); }

template <class T>
json json_value(const T& v) {
  return json(v);
}
template <class T>
json json_value(const std::optional<T>& v) {
  return v ? json(*v) : json(nullptr);
}

void append_json(std::string* out, const json& v) {
  *out += v.dump(-1, ' ', false, json::error_handler_t::replace);
}

struct JobColumn {
  const char* sql;
  void (*read)(const Stmt& s, int i, Job* j);
  const char* key = nullptr;  ///< the record's field, null: part of another field
  void (*write)(const Job& j, std::string* out) = nullptr;  ///< appends the field's JSON value
};

/// A column that is one member of Job, written under its own name.
template <auto M>
JobColumn column(const char* sql) {
  return {sql, [](const Stmt& s, int i, Job* j) { read_value(s, i, &(j->*M)); }, sql,
          [](const Job& j, std::string* out) { append_json(out, json_value(j.*M)); }};
}
/// A column that is one member of Job::progress (written as a whole by the "progress" column).
template <auto M>
void read_progress(const Stmt& s, int i, Job* j) {
  read_value(s, i, &(j->progress.*M));
}
/// A column holding JSON text the server wrote itself, embedded verbatim rather than parsed and
/// dumped again (most of the cost of listing jobs).
template <auto M>
JobColumn verbatim_json(const char* sql) {
  return {sql,
          [](const Stmt& s, int i, Job* j) {
            if (auto text = s.opt_text(i)) j->*M = *text;
          },
          sql, [](const Job& j, std::string* out) { *out += j.*M; }};
}

const std::vector<JobColumn>& job_columns() {
  static const std::vector<JobColumn> columns = {
      column<&Job::id>("id"),
      column<&Job::kind>("kind"),
      column<&Job::name>("name"),
      {"state",
       [](const Stmt& s, int i, Job* j) {
         j->state = find_enum<State>(s.text(i)).value_or(State::kFailed);
       },
       "state", [](const Job& j, std::string* out) { append_json(out, enum_name(j.state)); }},
      column<&Job::created_at>("created_at"),
      column<&Job::queued_at>("queued_at"),
      column<&Job::started_at>("started_at"),
      column<&Job::finished_at>("finished_at"),
      {"progress", read_progress<&Progress::fraction>, "progress",
       [](const Job& j, std::string* out) {
         append_json(out, {{"fraction", j.progress.fraction},
                           {"message", j.progress.message},
                           {"eta_s", json_value(j.progress.eta_s)}});
       }},
      {"message", read_progress<&Progress::message>},
      {"eta_s", read_progress<&Progress::eta_s>},
      column<&Job::attempt>("attempt"),
      column<&Job::pid>("pid"),
      column<&Job::exit_status>("exit_status"),
      column<&Job::signal>("signal"),
      column<&Job::error>("error"),
      column<&Job::log_tail>("log_tail"),
      column<&Job::cancel_requested>("cancel_requested"),
      column<&Job::resume_from>("resume_from"),
      column<&Job::checkpoint>("checkpoint"),
      verbatim_json<&Job::summary_json>("summary"),
      verbatim_json<&Job::spec_json>("spec"),
  };
  return columns;
}

/// "SELECT id, kind, ... FROM jobs": the columns the row reader expects, in its order.
const std::string& select_jobs() {
  static const std::string sql = [] {
    std::vector<std::string> cols;
    for (const auto& c : job_columns()) cols.emplace_back(c.sql);
    return "SELECT " + join(cols) + " FROM jobs";
  }();
  return sql;
}

Job read_job(const Stmt& s) {
  Job j;
  int i = 0;
  for (const auto& c : job_columns()) c.read(s, i++, &j);
  return j;
}

std::optional<Job> load_job(Db& db, std::int64_t id) {
  auto s = db.prepare(select_jobs() + " WHERE id = ?");
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_job(s);
}

// --- the transition table ---------------------------------------------------------------------
constexpr std::size_t kStates = static_cast<std::size_t>(State::kInterrupted) + 1;

struct ActionRule {
  Action action;
  Transition from[kStates];  ///< by the job's state, in State's order
  const char* refusal;       ///< the conflict's detail; {id} and {state} are replaced
};

constexpr Transition kRefuse{Effect::kRefuse};
constexpr Transition kEndCancelled{Effect::kFinish, State::kCancelled};
constexpr Transition kAskToStop{Effect::kRequestCancel, State::kRunning};
constexpr Transition kRequeue{Effect::kRequeue, State::kQueued};
constexpr Transition kRemove{Effect::kRemove};

// clang-format off
const ActionRule kActionRules[] = {
  //                 queued         running     succeeded failed    cancelled interrupted
  {Action::kCancel, {kEndCancelled, kAskToStop, kRefuse,  kRefuse,  kRefuse,  kRefuse},
   "job {id} already ended ({state})"},
  {Action::kResume, {kRefuse,       kRefuse,    kRefuse,  kRequeue, kRequeue, kRequeue},
   "job {id} is {state}; only interrupted, failed or cancelled jobs can be resumed"},
  {Action::kDelete, {kRefuse,       kRefuse,    kRemove,  kRemove,  kRemove,  kRemove},
   "job {id} is {state}; only finished jobs can be deleted (cancel it first)"},
};
// clang-format on

const ActionRule& rule(Action a) {
  for (const auto& r : kActionRules)
    if (r.action == a) return r;
  throw std::logic_error("no transition rule for action " + std::to_string(static_cast<int>(a)));
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (auto at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
  return s;
}

}  // namespace

bool is_terminal(State s) { return s != State::kQueued && s != State::kRunning; }

Transition transition(Action a, State from) {
  const auto i = static_cast<std::size_t>(from);
  if (i >= kStates) return {Effect::kRefuse, from};
  Transition t = rule(a).from[i];
  if (t.effect == Effect::kRefuse || t.effect == Effect::kRemove) t.to = from;
  return t;
}

std::string refusal_message(Action a, std::int64_t id, State from) {
  return replace_all(replace_all(rule(a).refusal, "{id}", std::to_string(id)), "{state}",
                     enum_name(from));
}

double now() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

// The record as JSON text, field by field in job_columns()' order.
std::string Job::to_json_text() const {
  std::string out = "{";
  for (const auto& c : job_columns()) {
    if (!c.key) continue;
    if (out.size() > 1) out += ',';
    out += '"';
    out += c.key;
    out += "\":";
    c.write(*this, &out);
  }
  return out + "}";
}

json Job::to_json() const { return json::parse(to_json_text()); }

std::int64_t insert_event(Db& db, std::int64_t job_id, const std::string& type, double time,
                          const json& data) {
  auto s = db.prepare("INSERT INTO events(job_id, type, time, data) VALUES(?, ?, ?, ?)");
  // Engines' log lines may hold invalid UTF-8: replaced, never a reason to lose the batch.
  s.bind(1, job_id).bind(2, type).bind(3, time).bind(
      4, data.dump(-1, ' ', false, json::error_handler_t::replace));
  s.run();
  return db.last_insert_id();
}

std::int64_t insert_metric(Db& db, std::int64_t job_id, std::int64_t step, const std::string& name,
                           double value, double time) {
  auto s = db.prepare(
      "INSERT INTO events(job_id, type, time, step, name, value) VALUES(?, 'metric', ?, ?, ?, ?)");
  s.bind(1, job_id).bind(2, time).bind(3, step).bind(4, name).bind(5, value);
  s.run();
  return db.last_insert_id();
}

bool apply_finish(Db& db, std::int64_t job_id, std::initializer_list<State> from, const Finish& f) {
  std::string in;
  for (State s : from) in += std::string(in.empty() ? "" : ", ") + "'" + enum_name(s) + "'";
  auto s = db.prepare(
      "UPDATE jobs SET state = ?1, finished_at = ?2, error = COALESCE(?3, error), "
      "exit_status = COALESCE(?4, exit_status), signal = COALESCE(?5, signal), "
      "log_tail = COALESCE(?6, log_tail), summary = COALESCE(?7, summary), "
      "progress = CASE WHEN ?1 = 'succeeded' THEN 1.0 ELSE progress END, "
      "eta_s = CASE WHEN ?1 = 'succeeded' THEN 0.0 ELSE NULL END "
      "WHERE id = ?8 AND state IN (" +
      in + ")");
  s.bind(1, enum_name(f.state)).bind(2, now()).bind(3, f.error).bind(4, f.exit_status);
  s.bind(5, f.signal).bind(6, f.log_tail);
  if (f.summary)
    s.bind(7, f.summary->dump(-1, ' ', false, json::error_handler_t::replace));
  else
    s.bind_null(7);
  s.bind(8, job_id);
  s.run();
  if (db.changes() != 1) return false;
  json ev = {{"state", enum_name(f.state)}};
  if (f.error) ev["error"] = *f.error;
  if (f.exit_status) ev["exit_status"] = *f.exit_status;
  if (f.signal) ev["signal"] = *f.signal;
  insert_event(db, job_id, "state", now(), ev);
  return true;
}

Store::Store(fs::path data_dir) : data_dir_(std::move(data_dir)) {
  std::error_code ec;
  fs::create_directories(data_dir_ / "runs", ec);
  if (ec)
    throw StoreError("cannot create data directory " + data_dir_.string() + ": " + ec.message());
  db_path_ = data_dir_ / "reorient.db";
  create_schema();
}

Store::~Store() = default;

fs::path Store::run_dir(std::int64_t id) const { return data_dir_ / "runs" / std::to_string(id); }

Store::Lease::~Lease() {
  if (!db_) return;
  std::lock_guard<std::mutex> lock(store_->pool_mu_);
  if (store_->idle_.size() < kMaxIdleConnections) store_->idle_.push_back(std::move(db_));
}

Store::Lease Store::conn() {
  {
    std::lock_guard<std::mutex> lock(pool_mu_);
    if (!idle_.empty()) {
      auto db = std::move(idle_.back());
      idle_.pop_back();
      return Lease(this, std::move(db));
    }
  }
  return Lease(this, std::make_unique<Db>(db_path_));
}

void Store::create_schema() {
  auto c = conn();
  // The version is read inside the write transaction: a statement left open from before it
  // would hold a read snapshot, and BEGIN IMMEDIATE on a connection whose snapshot is older
  // than another process's commit (a job process writing while the server restarts) fails
  // with SQLITE_BUSY at once, without waiting on the busy timeout.
  Txn t(*c);
  std::int64_t version = 0;
  {
    auto v = c->prepare("PRAGMA user_version");
    v.step();
    version = v.i64(0);
  }
  if (version > kSchemaVersion)
    throw StoreError(db_path_.string() + " was written by a newer reorient (schema " +
                     std::to_string(version) + ")");
  c->exec(kSchema);
  c->exec("PRAGMA user_version = " + std::to_string(kSchemaVersion));
  t.commit();
}

Store::Created Store::create_job(const JobSpec& spec, const std::optional<std::string>& idem_key,
                                 const std::string& body_hash) {
  auto c = conn();
  Txn t(*c);
  if (idem_key) {
    auto q = c->prepare("SELECT id, idem_hash FROM jobs WHERE idem_key = ?");
    q.bind(1, *idem_key);
    if (q.step()) {
      if (q.text(1) != body_hash)
        throw IdempotencyConflict("Idempotency-Key \"" + *idem_key +
                                  "\" was already used for a different request body (job " +
                                  std::to_string(q.i64(0)) + ")");
      return {q.i64(0), false};
    }
  }
  const double t0 = now();
  auto s = c->prepare(
      "INSERT INTO jobs(kind, name, spec, state, created_at, queued_at, idem_key, idem_hash) "
      "VALUES(?, ?, ?, 'queued', ?, ?, ?, ?)");
  s.bind(1, spec.kind).bind(2, spec.name);
  s.bind(3, spec.to_json().dump(-1, ' ', false, json::error_handler_t::replace));
  s.bind(4, t0).bind(5, t0);
  s.bind(6, idem_key);
  if (idem_key)
    s.bind(7, body_hash);
  else
    s.bind_null(7);
  s.run();
  const std::int64_t id = c->last_insert_id();
  insert_event(*c, id, "state", t0, {{"state", "queued"}, {"attempt", 0}});
  t.commit();
  return {id, true};
}

void Store::set_control_token(std::int64_t id, const std::string& token) {
  auto c = conn();
  auto s = c->prepare("INSERT OR IGNORE INTO control_tokens(job_id, token) VALUES(?, ?)");
  s.bind(1, id).bind(2, token);
  s.run();
}

std::optional<std::string> Store::control_token(std::int64_t id) {
  auto c = conn();
  auto s = c->prepare("SELECT token FROM control_tokens WHERE job_id = ?");
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return s.text(0);
}

std::int64_t Store::add_control(std::int64_t id, const json& body) {
  auto c = conn();
  auto s = c->prepare("INSERT INTO controls(job_id, time, body) VALUES(?, ?, ?)");
  s.bind(1, id).bind(2, now());
  s.bind(3, body.dump(-1, ' ', false, json::error_handler_t::replace));
  s.run();
  return c->last_insert_id();
}

std::vector<Store::Control> Store::controls_after(std::int64_t id, std::int64_t after_id,
                                                  int limit) {
  auto c = conn();
  auto s = c->prepare(
      "SELECT id, body FROM controls WHERE job_id = ? AND id > ? ORDER BY id LIMIT ?");
  s.bind(1, id).bind(2, after_id).bind(3, static_cast<std::int64_t>(limit));
  std::vector<Control> out;
  while (s.step()) out.push_back({s.i64(0), json::parse(s.text(1), nullptr, false)});
  return out;
}

std::optional<Job> Store::job(std::int64_t id) {
  auto c = conn();
  return load_job(*c, id);
}

std::optional<State> Store::job_state(std::int64_t id) {
  auto c = conn();
  auto s = c->prepare("SELECT state FROM jobs WHERE id = ?");
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return find_enum<State>(s.text(0));
}

std::vector<Job> Store::list_jobs(const JobFilter& f, std::int64_t* total) {
  std::string where = " WHERE 1 = 1";
  if (f.state) where += " AND state = ?1";
  if (f.kind) where += " AND kind = ?2";
  auto c = conn();
  auto bind_filters = [&](Stmt& s) {
    if (f.state) s.bind(1, enum_name(*f.state));
    if (f.kind) s.bind(2, *f.kind);
  };
  if (total) {
    auto cnt = c->prepare("SELECT COUNT(*) FROM jobs" + where);
    bind_filters(cnt);
    cnt.step();
    *total = cnt.i64(0);
  }
  auto s = c->prepare(select_jobs() + where + " ORDER BY id DESC LIMIT ?3 OFFSET ?4");
  bind_filters(s);
  s.bind(3, f.limit).bind(4, f.offset);
  std::vector<Job> out;
  while (s.step()) out.push_back(read_job(s));
  return out;
}

std::vector<std::int64_t> Store::queued_jobs(int limit) {
  auto c = conn();
  auto s = c->prepare("SELECT id FROM jobs WHERE state = 'queued' ORDER BY queued_at, id LIMIT ?");
  s.bind(1, limit);
  std::vector<std::int64_t> out;
  while (s.step()) out.push_back(s.i64(0));
  return out;
}

std::vector<Job> Store::jobs_in_state(State st) {
  auto c = conn();
  auto s = c->prepare(select_jobs() + " WHERE state = ? ORDER BY id");
  s.bind(1, enum_name(st));
  std::vector<Job> out;
  while (s.step()) out.push_back(read_job(s));
  return out;
}

bool Store::mark_running(std::int64_t id) {
  auto c = conn();
  Txn t(*c);
  auto s = c->prepare(
      "UPDATE jobs SET state = 'running', started_at = ?, finished_at = NULL, pid = NULL, "
      "exit_status = NULL, signal = NULL, error = NULL, log_tail = NULL, cancel_requested = 0, "
      "progress = 0, message = '', eta_s = NULL WHERE id = ? AND state = 'queued'");
  s.bind(1, now()).bind(2, id);
  s.run();
  if (c->changes() != 1) return false;
  auto a = c->prepare("SELECT attempt FROM jobs WHERE id = ?");
  a.bind(1, id);
  a.step();
  insert_event(*c, id, "state", now(), {{"state", "running"}, {"attempt", a.i64(0)}});
  t.commit();
  return true;
}

void Store::set_pid(std::int64_t id, std::int64_t pid) {
  auto c = conn();
  auto s = c->prepare("UPDATE jobs SET pid = ? WHERE id = ?");
  s.bind(1, pid).bind(2, id);
  s.run();
}

bool Store::finish(std::int64_t id, std::initializer_list<State> from, const Finish& f) {
  auto c = conn();
  Txn t(*c);
  const bool changed = apply_finish(*c, id, from, f);
  t.commit();
  return changed;
}

void Store::record_exit(std::int64_t id, const Finish& f) {
  auto c = conn();
  auto s = c->prepare(
      "UPDATE jobs SET exit_status = COALESCE(exit_status, ?), signal = COALESCE(signal, ?), "
      "log_tail = COALESCE(log_tail, ?) WHERE id = ?");
  s.bind(1, f.exit_status).bind(2, f.signal).bind(3, f.log_tail).bind(4, id);
  s.run();
}

// request_cancel, resume and delete_job do what transition() says for the job's current state,
// inside one transaction with the read of that state.

namespace {
[[noreturn]] void unsupported(Action a, const Transition& t) {
  throw std::logic_error(std::string("the transition table's effect ") +
                         std::to_string(static_cast<int>(t.effect)) + " is not one " +
                         enum_name(a) + " can apply");
}
}  // namespace

CancelOutcome Store::request_cancel(std::int64_t id, State* state) {
  auto c = conn();
  Txn t(*c);
  auto job = load_job(*c, id);
  if (!job) return CancelOutcome::kNotFound;
  *state = job->state;
  const Transition tr = transition(Action::kCancel, job->state);
  switch (tr.effect) {
    case Effect::kRefuse:
      return CancelOutcome::kTerminal;
    case Effect::kFinish: {
      Finish f;
      f.state = tr.to;
      apply_finish(*c, id, {job->state}, f);
      t.commit();
      *state = tr.to;
      return CancelOutcome::kCancelledQueued;
    }
    case Effect::kRequestCancel: {
      if (job->cancel_requested) return CancelOutcome::kAlreadyRequested;
      auto s = c->prepare("UPDATE jobs SET cancel_requested = 1 WHERE id = ?");
      s.bind(1, id);
      s.run();
      insert_event(*c, id, "state", now(),
                   {{"state", enum_name(tr.to)}, {"cancel_requested", true}});
      t.commit();
      return CancelOutcome::kRequested;
    }
    case Effect::kRequeue:
    case Effect::kRemove:
      break;
  }
  unsupported(Action::kCancel, tr);
}

ResumeOutcome Store::resume(std::int64_t id, State* state) {
  auto c = conn();
  Txn t(*c);
  auto job = load_job(*c, id);
  if (!job) return ResumeOutcome::kNotFound;
  *state = job->state;
  const Transition tr = transition(Action::kResume, job->state);
  if (tr.effect == Effect::kRefuse) return ResumeOutcome::kNotResumable;
  if (tr.effect != Effect::kRequeue) unsupported(Action::kResume, tr);
  auto s = c->prepare(
      "UPDATE jobs SET state = ?, queued_at = ?, attempt = attempt + 1, "
      "resume_from = checkpoint, finished_at = NULL, pid = NULL, exit_status = NULL, "
      "signal = NULL, error = NULL, log_tail = NULL, cancel_requested = 0 WHERE id = ?");
  s.bind(1, enum_name(tr.to)).bind(2, now()).bind(3, id);
  s.run();
  insert_event(*c, id, "state", now(),
               {{"state", enum_name(tr.to)},
                {"attempt", job->attempt + 1},
                {"resume_from", json_value(job->checkpoint)}});
  t.commit();
  *state = tr.to;
  return ResumeOutcome::kQueued;
}

DeleteOutcome Store::delete_job(std::int64_t id, State* state) {
  {
    auto c = conn();
    Txn t(*c);
    auto job = load_job(*c, id);
    if (!job) return DeleteOutcome::kNotFound;
    *state = job->state;
    const Transition tr = transition(Action::kDelete, job->state);
    if (tr.effect == Effect::kRefuse) return DeleteOutcome::kNotTerminal;
    if (tr.effect != Effect::kRemove) unsupported(Action::kDelete, tr);
    auto s = c->prepare("DELETE FROM jobs WHERE id = ?");
    s.bind(1, id);
    s.run();
    t.commit();
  }
  std::error_code ec;
  fs::remove_all(run_dir(id), ec);  // best effort: the rows are gone either way
  return DeleteOutcome::kDeleted;
}

}  // namespace reorient::store
