// Reads of the append-only part of the store: events, metrics, snapshots, artifacts.
#include "server/store.h"

namespace reorient::store {
namespace {

Event read_event(const Stmt& s) {
  Event e;
  e.id = s.i64(0);
  e.job_id = s.i64(1);
  e.type = s.text(2);
  e.time = s.f64(3);
  if (e.type == "metric") {
    e.data = {{"step", s.i64(4)}, {"name", s.text(5)}, {"value", s.f64(6)}, {"wall_time", e.time}};
  } else if (auto d = s.opt_text(7)) {
    e.data = json::parse(*d, nullptr, /*allow_exceptions=*/false);
    if (e.data.is_discarded()) e.data = json::object();
  } else {
    e.data = json::object();
  }
  return e;
}

SnapshotInfo read_snapshot(const Stmt& s) {
  SnapshotInfo i;
  i.id = s.i64(0);
  i.job_id = s.i64(1);
  i.kind = s.text(2);
  i.name = s.text(3);
  i.step = s.i64(4);
  i.mime = s.text(5);
  i.path = s.text(6);
  i.size = s.i64(7);
  i.time = s.f64(8);
  return i;
}

const char* kSnapshotColumns = "id, job_id, kind, name, step, mime, path, size, time";

}  // namespace

json SnapshotInfo::to_json() const {
  return {{"sid", id},    {"kind", kind}, {"name", name}, {"step", step},
          {"mime", mime}, {"size", size}, {"time", time}};
}

std::vector<Event> Store::events_after(std::int64_t job_id, std::int64_t after_id, int limit,
                                       const std::vector<std::string>& types) {
  std::string sql =
      "SELECT id, job_id, type, time, step, name, value, data FROM events "
      "WHERE job_id = ? AND id > ?";
  if (!types.empty()) {
    sql += " AND type IN (";
    for (std::size_t i = 0; i < types.size(); ++i) sql += i ? ", ?" : "?";
    sql += ")";
  }
  sql += " ORDER BY id LIMIT ?";
  auto c = conn();
  auto s = c->prepare(sql);
  int i = 1;
  s.bind(i++, job_id);
  s.bind(i++, after_id);
  for (const auto& t : types) s.bind(i++, t);
  s.bind(i, limit);
  std::vector<Event> out;
  while (s.step()) out.push_back(read_event(s));
  return out;
}

std::vector<Metric> Store::metrics(std::int64_t job_id, const MetricQuery& q) {
  std::string sql =
      "SELECT id, step, name, value, time FROM events WHERE job_id = ?1 AND type = 'metric' "
      "AND id > ?2";
  if (q.name) sql += " AND name = ?3";
  if (q.since_step) sql += " AND step > ?4";
  sql += " ORDER BY id LIMIT ?5";
  auto c = conn();
  auto s = c->prepare(sql);
  s.bind(1, job_id).bind(2, q.after_id);
  if (q.name) s.bind(3, *q.name);
  if (q.since_step) s.bind(4, *q.since_step);
  s.bind(5, q.limit);
  std::vector<Metric> out;
  while (s.step()) out.push_back({s.i64(0), s.i64(1), s.text(2), s.f64(3), s.f64(4)});
  return out;
}

std::vector<Series> Store::series(std::int64_t job_id) {
  auto c = conn();
  auto s = c->prepare(
      "SELECT name, count, last_step, last_value FROM metric_series WHERE job_id = ? "
      "ORDER BY name");
  s.bind(1, job_id);
  std::vector<Series> out;
  while (s.step()) out.push_back({s.text(0), s.i64(1), s.i64(2), s.f64(3)});
  return out;
}

std::optional<SnapshotInfo> Store::snapshot(std::int64_t job_id, std::int64_t sid) {
  auto c = conn();
  auto s = c->prepare(std::string("SELECT ") + kSnapshotColumns +
                      " FROM snapshots WHERE job_id = ? AND id = ?");
  s.bind(1, job_id).bind(2, sid);
  if (!s.step()) return std::nullopt;
  return read_snapshot(s);
}

std::optional<SnapshotInfo> Store::latest_snapshot(std::int64_t job_id, const std::string& kind,
                                                   const std::optional<std::string>& name) {
  auto c = conn();
  auto s = c->prepare(std::string("SELECT ") + kSnapshotColumns +
                      " FROM snapshots WHERE job_id = ?1 AND kind = ?2" +
                      (name ? " AND name = ?3" : "") + " ORDER BY id DESC LIMIT 1");
  s.bind(1, job_id).bind(2, kind);
  if (name) s.bind(3, *name);
  if (!s.step()) return std::nullopt;
  return read_snapshot(s);
}

std::vector<SnapshotInfo> Store::snapshots(std::int64_t job_id,
                                           const std::optional<std::string>& kind, int limit) {
  auto c = conn();
  auto s =
      c->prepare(std::string("SELECT ") + kSnapshotColumns + " FROM snapshots WHERE job_id = ?1" +
                 (kind ? " AND kind = ?2" : "") + " ORDER BY id DESC LIMIT ?3");
  s.bind(1, job_id);
  if (kind) s.bind(2, *kind);
  s.bind(3, limit);
  std::vector<SnapshotInfo> out;
  while (s.step()) out.push_back(read_snapshot(s));
  return out;
}

std::vector<ArtifactInfo> Store::artifacts(std::int64_t job_id) {
  auto c = conn();
  auto s = c->prepare("SELECT path, size, time FROM artifacts WHERE job_id = ? ORDER BY path");
  s.bind(1, job_id);
  std::vector<ArtifactInfo> out;
  while (s.step()) out.push_back({s.text(0), s.i64(1), s.f64(2)});
  return out;
}

std::int64_t Store::append_event(std::int64_t job_id, const std::string& type, const json& data) {
  auto c = conn();
  Txn t(*c);
  const auto id = insert_event(*c, job_id, type, now(), data);
  t.commit();
  return id;
}

}  // namespace reorient::store
