// Handlers of what a job produced: metrics, log, artifacts, snapshots (clouds, frames).
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <deque>
#include <fstream>
#include <map>

#include "engine/core/fs.h"
#include "engine/geometry/cloud_codec.h"
#include "engine/geometry/ply.h"
#include "server/app.h"
#include "server/handlers.h"
#include "server/problem.h"
#include "server/request_guard.h"

namespace reorient::api {
namespace {

namespace fs = std::filesystem;

constexpr int kMetricsDefaultLimit = 10000;
constexpr int kMetricsMaxLimit = 100000;
constexpr std::size_t kMaxListedArtifacts = 10000;
constexpr std::int64_t kMaxLogChunk = 4 << 20;

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string format_double(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string read_snapshot_payload(App& app, const store::SnapshotInfo& s) {
  const auto p = app.store.run_dir(s.job_id) / s.path;
  std::error_code ec;
  if (!fs::is_regular_file(p, ec))
    throw ApiError(404, "snapshot " + std::to_string(s.id) +
                            " is no longer kept (older "
                            "snapshots of one name are pruned)");
  return read_file(p);
}

void snapshot_headers(httplib::Response& res, const store::SnapshotInfo& s) {
  res.set_header("X-Snapshot-Id", std::to_string(s.id));
  res.set_header("X-Snapshot-Step", std::to_string(s.step));
  res.set_header("X-Snapshot-Name", s.name);
  res.set_header("ETag", "\"" + std::to_string(s.id) + "\"");
  res.set_header("Cache-Control", "no-cache");
}

std::string cloud_to_ply(const std::string& rcld) {
  const auto clouds = decode_clouds(rcld);
  PointCloud all;
  for (const auto& c : clouds)
    all.values().insert(all.values().end(), c.values().begin(), c.values().end());
  static std::atomic<int> counter{0};
  const fs::path tmp = fs::temp_directory_path() / ("reorient-cloud-" + std::to_string(::getpid()) +
                                                    "-" + std::to_string(counter++) + ".ply");
  write_ply(tmp, all, PlyFormat::kBinary);
  std::string bytes = read_file(tmp);
  std::error_code ec;
  fs::remove(tmp, ec);
  return bytes;
}

std::string percent_encode(const std::string& s) {
  static const char* kHex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : s) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

}  // namespace

std::string artifact_url(std::int64_t job_id, const std::string& path) {
  return job_url(job_id) + "/artifacts/" + path;
}

std::optional<std::string> snapshot_url(std::int64_t job_id, std::int64_t sid,
                                        const std::string& kind, const std::string& name) {
  if (kind == "cloud") return job_url(job_id) + "/clouds/" + std::to_string(sid);
  if (kind == "frame") return job_url(job_id) + "/frames/latest?name=" + percent_encode(name);
  return std::nullopt;
}

json snapshot_json(const store::SnapshotInfo& s) {
  json j = s.to_json();
  if (auto url = snapshot_url(s.job_id, s.id, s.kind, s.name)) j["url"] = *url;
  return j;
}

void add_snapshot_url(std::int64_t job_id, json* data) {
  if (!data->is_object()) return;
  const auto sid = data->find("sid");
  const auto kind = data->find("kind");
  const auto name = data->find("name");
  if (sid == data->end() || !sid->is_number_integer() || kind == data->end() ||
      !kind->is_string())
    return;
  const std::string n = name != data->end() && name->is_string() ? name->get<std::string>() : "";
  if (auto url = snapshot_url(job_id, sid->get<std::int64_t>(), kind->get<std::string>(), n))
    (*data)["url"] = *url;
}

void get_metrics(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {"name", "since_step", "after_id", "limit", "format"});
  const auto id = existing_job_id(app, req);
  store::MetricQuery q;
  q.limit = kMetricsDefaultLimit;
  if (req.has_param("name")) {
    q.name = req.get_param_value("name");
    if (q.name->empty() || q.name->size() > 200)
      throw ApiError(400, "name must be 1 to 200 characters", "name");
  }
  if (req.has_param("since_step"))
    q.since_step =
        parse_int_param(req.get_param_value("since_step"), "since_step", -(1LL << 53), 1LL << 53);
  if (req.has_param("after_id"))
    q.after_id = parse_int_param(req.get_param_value("after_id"), "after_id", 0, 1LL << 53);
  if (req.has_param("limit"))
    q.limit = static_cast<int>(
        parse_int_param(req.get_param_value("limit"), "limit", 1, kMetricsMaxLimit));
  const std::string format = req.has_param("format") ? req.get_param_value("format") : "json";
  if (format != "json" && format != "csv")
    throw ApiError(400, "format must be json or csv, got \"" + format.substr(0, 20) + "\"",
                   "format");
  const auto rows = app.store.metrics(id, q);
  const bool more = static_cast<int>(rows.size()) == q.limit;
  const std::int64_t next = more ? rows.back().id : 0;
  if (format == "csv") {
    std::string out = "step,name,value,wall_time\n";
    for (const auto& m : rows)
      out += std::to_string(m.step) + "," + csv_field(m.name) + "," + format_double(m.value) + "," +
             format_double(m.wall_time) + "\n";
    if (more) res.set_header("X-Next-After-Id", std::to_string(next));
    res.set_content(out, "text/csv; charset=utf-8");
    return;
  }
  json list = json::array();
  for (const auto& m : rows)
    list.push_back({{"id", m.id},
                    {"step", m.step},
                    {"name", m.name},
                    {"value", m.value},
                    {"wall_time", m.wall_time}});
  send_json(
      res,
      {{"job_id", id}, {"metrics", list}, {"next_after_id", more ? json(next) : json(nullptr)}});
}

void get_log(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {"offset", "tail"});
  const auto id = existing_job_id(app, req);
  const auto path = app.store.run_dir(id) / "log.txt";
  std::error_code ec;
  const auto size =
      fs::is_regular_file(path, ec) ? static_cast<std::int64_t>(fs::file_size(path, ec)) : 0;
  res.set_header("X-Log-Size", std::to_string(size));
  if (req.has_param("tail")) {
    const auto n = parse_int_param(req.get_param_value("tail"), "tail", 1, 100000);
    std::ifstream in(path, std::ios::binary);
    std::deque<std::string> lines;
    std::string line;
    while (std::getline(in, line)) {
      lines.push_back(std::move(line));
      if (lines.size() > static_cast<std::size_t>(n)) lines.pop_front();
    }
    std::string out;
    for (const auto& l : lines) out += l + "\n";
    res.set_content(out, "text/plain; charset=utf-8");
    return;
  }
  if (req.has_param("offset")) {
    const auto off = parse_int_param(req.get_param_value("offset"), "offset", 0, 1LL << 53);
    std::string out;
    if (off < size) {
      std::ifstream in(path, std::ios::binary);
      in.seekg(off);
      out.resize(static_cast<std::size_t>(std::min(size - off, kMaxLogChunk)));
      in.read(out.data(), static_cast<std::streamsize>(out.size()));
      out.resize(static_cast<std::size_t>(in.gcount()));
    }
    res.set_content(out, "text/plain; charset=utf-8");
    return;
  }
  if (size == 0) return res.set_content("", "text/plain; charset=utf-8");
  send_file(res, path.string(), "text/plain; charset=utf-8");
}

void list_artifacts(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  const auto id = existing_job_id(app, req);
  std::map<std::string, store::ArtifactInfo> announced;
  for (auto& a : app.store.artifacts(id)) announced[a.path] = a;
  const fs::path root = app.store.run_dir(id) / "artifacts";
  json list = json::array();
  std::error_code ec;
  if (fs::is_directory(root, ec)) {
    fs::recursive_directory_iterator it(root, fs::directory_options::skip_permission_denied, ec);
    for (; !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      if (list.size() >= kMaxListedArtifacts) break;
      std::error_code e2;
      if (!it->is_regular_file(e2) || it->is_symlink(e2)) continue;
      const std::string rel = fs::relative(it->path(), root, e2).generic_string();
      if (e2 || rel.find(".tmp.") != std::string::npos) continue;  // half-written atomic files
      const auto size = it->file_size(e2);
      list.push_back({{"path", rel},
                      {"size", e2 ? 0 : size},
                      {"announced", announced.count(rel) > 0},
                      {"content_type", content_type_for(rel)},
                      {"url", artifact_url(id, rel)}});
    }
  }
  std::sort(list.begin(), list.end(),
            [](const json& a, const json& b) { return a["path"] < b["path"]; });
  send_json(res, {{"job_id", id}, {"artifacts", list}});
}

void get_artifact(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  const auto id = existing_job_id(app, req);
  const std::string rel = req.matches[2];
  const auto path = resolve_inside(app.store.run_dir(id) / "artifacts", rel);
  if (!path)
    throw ApiError(400,
                   "artifact path must be relative and stay inside the job's artifacts/ "
                   "(no \"..\", no absolute paths, no links leading outside)",
                   "path");
  std::error_code ec;
  if (!fs::is_regular_file(*path, ec))
    throw ApiError(404,
                   "job " + std::to_string(id) + " has no artifact \"" + rel.substr(0, 200) + "\"");
  const std::string type = content_type_for(path->filename().string());
  // Artifacts are job output, not part of the dashboard: never let them run as a page.
  res.set_header("Content-Security-Policy", "sandbox; default-src 'none'");
  if (type.rfind("text/html", 0) == 0 || type.rfind("text/javascript", 0) == 0 ||
      type == "image/svg+xml" || type == "application/octet-stream")
    res.set_header("Content-Disposition",
                   "attachment; filename=\"" + path->filename().string() + "\"");
  send_file(res, path->string(), type);
}

void list_snapshots(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {"kind", "limit"});
  const auto id = existing_job_id(app, req);
  std::optional<std::string> kind;
  if (req.has_param("kind")) {
    kind = req.get_param_value("kind");
    if (*kind != "cloud" && *kind != "frame" && *kind != "plot")
      throw ApiError(400, "kind must be cloud, frame or plot", "kind");
  }
  int limit = 100;
  if (req.has_param("limit"))
    limit = static_cast<int>(parse_int_param(req.get_param_value("limit"), "limit", 1, 1000));
  json list = json::array();
  for (const auto& s : app.store.snapshots(id, kind, limit)) list.push_back(snapshot_json(s));
  send_json(res, {{"job_id", id}, {"snapshots", list}});
}

void get_cloud(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {"format", "name"});
  const auto id = existing_job_id(app, req);
  const std::string sid = req.matches[2];
  const std::string format = req.has_param("format") ? req.get_param_value("format") : "rcld";
  if (format != "rcld" && format != "ply")
    throw ApiError(400, "format must be rcld or ply, got \"" + format.substr(0, 20) + "\"",
                   "format");
  std::optional<store::SnapshotInfo> s;
  if (sid == "latest") {
    std::optional<std::string> name;
    if (req.has_param("name")) name = req.get_param_value("name");
    s = app.store.latest_snapshot(id, "cloud", name);
    if (!s) throw ApiError(404, "job " + std::to_string(id) + " has published no cloud yet");
  } else {
    s = app.store.snapshot(id, parse_id(sid, "snapshot id"));
    if (!s) throw ApiError(404, "job " + std::to_string(id) + " has no snapshot " + sid);
    if (s->kind != "cloud") throw ApiError(404, "snapshot " + sid + " is a " + s->kind);
  }
  const std::string bytes = read_snapshot_payload(app, *s);
  snapshot_headers(res, *s);
  if (format == "ply") {
    res.set_header("Content-Disposition",
                   "attachment; filename=\"" + s->name + "-" + std::to_string(s->id) + ".ply\"");
    res.set_content(cloud_to_ply(bytes), "application/x-ply");
  } else {
    res.set_content(bytes, s->mime);
  }
}

void get_latest_frame(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {"name"});
  const auto id = existing_job_id(app, req);
  std::optional<std::string> name;
  if (req.has_param("name")) name = req.get_param_value("name");
  const auto s = app.store.latest_snapshot(id, "frame", name);
  if (!s)
    throw ApiError(404, "job " + std::to_string(id) + " has published no frame" +
                            (name ? " named \"" + name->substr(0, 80) + "\"" : std::string()));
  snapshot_headers(res, *s);
  if (req.get_header_value("If-None-Match") == "\"" + std::to_string(s->id) + "\"") {
    res.status = 304;
    return;
  }
  res.set_content(read_snapshot_payload(app, *s), s->mime);
}

}  // namespace reorient::api
