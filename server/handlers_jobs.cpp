// Handlers of the job resource: health, version, kinds, submit, list, get, cancel, resume,
// delete.
#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include "engine/core/fs.h"
#include "engine/jobs/registry.h"
#include "server/app.h"
#include "server/handlers.h"
#include "server/problem.h"
#include "server/process.h"
#include "server/request_guard.h"
#include "server/version.h"

namespace reorient::api {
namespace {

namespace fs = std::filesystem;

constexpr int kMaxPageSize = 1000;

std::optional<std::string> idempotency_key(const httplib::Request& req) {
  if (!req.has_header("Idempotency-Key")) return std::nullopt;
  std::string k = req.get_header_value("Idempotency-Key");
  // RFC 8941 sf-string form ("...") is accepted as well as a bare token.
  if (k.size() >= 2 && k.front() == '"' && k.back() == '"') k = k.substr(1, k.size() - 2);
  const bool printable =
      std::all_of(k.begin(), k.end(), [](char c) { return c > 0x20 && c < 0x7f; });
  if (k.empty() || k.size() > 200 || !printable)
    throw ApiError(400, "Idempotency-Key must be 1 to 200 printable ASCII characters",
                   "Idempotency-Key");
  return k;
}

}  // namespace

std::string job_url(std::int64_t id) { return "/api/jobs/" + std::to_string(id); }

// The names of the URL's query parameters (a form-encoded body also lands in req.params, but
// only the query string is checked).
std::vector<std::string> query_names(const httplib::Request& req) {
  std::vector<std::string> names;
  const auto q = req.target.find('?');
  if (q == std::string::npos) return names;
  std::stringstream ss(req.target.substr(q + 1));
  std::string pair;
  while (std::getline(ss, pair, '&')) {
    if (pair.empty()) continue;
    names.push_back(httplib::detail::decode_url(pair.substr(0, pair.find('=')), true));
  }
  return names;
}

void only_params(const httplib::Request& req, std::initializer_list<const char*> known) {
  for (const auto& name : query_names(req)) {
    if (name == "access_token") continue;
    bool ok = false;
    for (const char* k : known) ok |= name == k;
    if (!ok) {
      const std::string list = join(std::vector<std::string>(known.begin(), known.end()));
      throw ApiError(400,
                     "unknown query parameter \"" + name.substr(0, 40) + "\"" +
                         (list.empty() ? " (this endpoint takes none)" : " (known: " + list + ")"),
                     name.substr(0, 40));
    }
  }
}

void send_json(httplib::Response& res, const json& body, int status) {
  res.status = status;
  res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

std::int64_t existing_job_id(App& app, const httplib::Request& req) {
  const std::int64_t id = parse_id(req.matches[1], "job id");
  if (!app.store.job_state(id)) throw ApiError(404, "no job " + std::to_string(id));
  return id;
}

void get_health(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  send_json(res, {{"status", "ok"},
                  {"version", REORIENT_VERSION},
                  {"scheduler", app.scheduler.status()},
                  {"streams", {{"active", app.hub.active()}, {"max", app.hub.max()}}}});
}

void get_version(App&, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  send_json(res, version_info());
}

void get_kinds(App&, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  send_json(res, builtin_registry().describe());
}

void list_presets(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  constexpr std::size_t kMaxPresets = 200;
  constexpr std::uintmax_t kMaxPresetBytes = 1 << 20;
  std::vector<fs::path> files;
  std::error_code ec;
  if (!app.options.configs_dir.empty() && fs::is_directory(app.options.configs_dir, ec))
    for (const auto& e : fs::directory_iterator(app.options.configs_dir, ec))
      if (e.path().extension() == ".json" && e.is_regular_file(ec)) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (files.size() > kMaxPresets) files.resize(kMaxPresets);
  json list = json::array();
  for (const auto& f : files) {
    json p = {{"name", f.stem().string()}, {"file", f.filename().string()}};
    try {
      if (fs::file_size(f) > kMaxPresetBytes) throw std::runtime_error("larger than 1 MiB");
      json doc = parse_json_body(read_file(f));
      builtin_registry().validate(doc);  // a preset that would be rejected is listed as an error
      p["spec"] = std::move(doc);        // as written (defaults are filled in on submit)
    } catch (const std::exception& e) {
      p["error"] = e.what();  // listed, so a broken preset is visible rather than missing
    }
    list.push_back(p);
  }
  send_json(res, {{"presets", list}});
}

void list_jobs(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {"state", "kind", "limit", "offset"});
  store::JobFilter f;
  if (req.has_param("state")) {
    const std::string s = req.get_param_value("state");
    f.state = find_enum<store::State>(s);
    if (!f.state)
      throw ApiError(
          400, "unknown state \"" + s.substr(0, 40) + "\" (" + enum_name_join<store::State>() + ")",
          "state");
  }
  if (req.has_param("kind")) {
    f.kind = req.get_param_value("kind");
    if (f.kind->empty() || f.kind->size() > 200)
      throw ApiError(400, "kind must be 1 to 200 characters", "kind");
  }
  if (req.has_param("limit"))
    f.limit =
        static_cast<int>(parse_int_param(req.get_param_value("limit"), "limit", 1, kMaxPageSize));
  if (req.has_param("offset"))
    f.offset = static_cast<int>(
        parse_int_param(req.get_param_value("offset"), "offset", 0, 1'000'000'000));
  std::int64_t total = 0;
  std::string body = "{\"jobs\":[";
  bool first = true;
  for (const auto& j : app.store.list_jobs(f, &total)) {
    if (!first) body += ',';
    body += j.to_json_text();
    first = false;
  }
  body += "],\"total\":" + std::to_string(total) + ",\"limit\":" + std::to_string(f.limit) +
          ",\"offset\":" + std::to_string(f.offset) + "}";
  res.set_content(body, "application/json");
}

void submit_job(App& app, const httplib::Request& req, httplib::Response& res) {
  if (req.has_header("Content-Type")) {
    const std::string ct = req.get_header_value("Content-Type");
    if (ct.find("json") == std::string::npos)
      throw ApiError(415,
                     "Content-Type must be application/json, got \"" + ct.substr(0, 60) + "\"");
  }
  only_params(req, {});
  const auto key = idempotency_key(req);
  const json doc = parse_json_body(req.body);
  const JobSpec spec = builtin_registry().validate(doc);  // ConfigError -> 422 with the field
  check_job_limits(app.options.job_limits, spec.limits);  // 422: above the operator's maxima
  app.paths.check(builtin_registry().find(spec.kind)->schema(), spec.config);  // 403 outside
  const auto created = app.store.create_job(spec, key, canonical_hash(doc));
  if (created.created) {
    app.scheduler.wake();
    app.hub.notify();
  }
  auto job = app.store.job(created.id);
  res.set_header("Location", job_url(created.id));
  json answer = {{"id", created.id},
                 {"state", enum_name(job ? job->state : store::State::kQueued)},
                 {"url", job_url(created.id)},
                 {"created", created.created}};
  // A kind that takes controls: its token, to this answer only (and to a replay of it).
  if (builtin_registry().find(spec.kind)->control) {
    if (created.created) app.store.set_control_token(created.id, new_control_token());
    if (auto token = app.store.control_token(created.id)) answer["control_token"] = *token;
  }
  send_json(res, answer, created.created ? 201 : 200);
}

void get_job(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  const auto id = existing_job_id(app, req);
  auto job = app.store.job(id);
  if (!job) throw ApiError(404, "no job " + std::to_string(id));
  json series = json::array();
  for (const auto& s : app.store.series(id))
    series.push_back({{"name", s.name},
                      {"count", s.count},
                      {"last_step", s.last_step},
                      {"last_value", s.last_value}});
  std::string body = job->to_json_text();
  body.pop_back();  // the closing brace: the metric series go in as one more field
  body += ",\"metrics\":" + series.dump(-1, ' ', false, json::error_handler_t::replace) + "}";
  res.set_content(body, "application/json");
}

void delete_job(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  const auto id = parse_id(req.matches[1], "job id");
  store::State state;
  switch (app.store.delete_job(id, &state)) {
    case store::DeleteOutcome::kNotFound:
      throw ApiError(404, "no job " + std::to_string(id));
    case store::DeleteOutcome::kNotTerminal:
      throw ApiError(409, store::refusal_message(store::Action::kDelete, id, state));
    case store::DeleteOutcome::kDeleted:
      break;
  }
  app.hub.notify();
  send_json(res, {{"id", id}, {"deleted", true}});
}

void cancel_job(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  const auto id = parse_id(req.matches[1], "job id");
  store::State state;
  const auto outcome = app.store.request_cancel(id, &state);
  switch (outcome) {
    case store::CancelOutcome::kNotFound:
      throw ApiError(404, "no job " + std::to_string(id));
    case store::CancelOutcome::kTerminal:
      throw ApiError(409, store::refusal_message(store::Action::kCancel, id, state));
    case store::CancelOutcome::kCancelledQueued:
      app.hub.notify();
      send_json(res, {{"id", id}, {"state", "cancelled"}});
      return;
    case store::CancelOutcome::kRequested:
    case store::CancelOutcome::kAlreadyRequested:
      app.scheduler.wake();
      app.hub.notify();
      send_json(res,
                {{"id", id},
                 {"state", "running"},
                 {"cancel_requested", true},
                 {"grace_s", app.options.grace_s}},
                202);
      return;
  }
}

void resume_job(App& app, const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  const auto id = parse_id(req.matches[1], "job id");
  store::State state;
  switch (app.store.resume(id, &state)) {
    case store::ResumeOutcome::kNotFound:
      throw ApiError(404, "no job " + std::to_string(id));
    case store::ResumeOutcome::kNotResumable:
      throw ApiError(409, store::refusal_message(store::Action::kResume, id, state));
    case store::ResumeOutcome::kQueued:
      break;
  }
  app.scheduler.wake();
  app.hub.notify();
  auto job = app.store.job(id);
  send_json(res,
            {{"id", id},
             {"state", "queued"},
             {"attempt", job ? job->attempt : 0},
             {"resume_from", job && job->resume_from ? json(*job->resume_from) : json()}},
            202);
}

std::string content_type_for(const std::string& filename) {
  const auto dot = filename.rfind('.');
  std::string ext = dot == std::string::npos ? "" : filename.substr(dot + 1);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  static const std::map<std::string, std::string> types = {
      {"html", "text/html; charset=utf-8"},
      {"js", "text/javascript; charset=utf-8"},
      {"mjs", "text/javascript; charset=utf-8"},
      {"css", "text/css; charset=utf-8"},
      {"json", "application/json"},
      {"map", "application/json"},
      {"svg", "image/svg+xml"},
      {"png", "image/png"},
      {"jpg", "image/jpeg"},
      {"jpeg", "image/jpeg"},
      {"gif", "image/gif"},
      {"ico", "image/x-icon"},
      {"webp", "image/webp"},
      {"woff", "font/woff"},
      {"woff2", "font/woff2"},
      {"txt", "text/plain; charset=utf-8"},
      {"log", "text/plain; charset=utf-8"},
      {"csv", "text/csv; charset=utf-8"},
      {"ply", "application/x-ply"},
      {"rcld", "application/x-reorient-cloud"},
      {"wasm", "application/wasm"},
      {"webmanifest", "application/manifest+json"}};
  auto it = types.find(ext);
  return it == types.end() ? "application/octet-stream" : it->second;
}

void send_file(httplib::Response& res, const std::string& path, const std::string& content_type) {
  auto in = std::make_shared<std::ifstream>(path, std::ios::binary);
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (!*in || ec || !std::filesystem::is_regular_file(path, ec))
    throw ApiError(404, "no such file");
  res.set_content_provider(static_cast<std::size_t>(size), content_type,
                           [in](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                             char buf[64 * 1024];
                             in->clear();
                             in->seekg(static_cast<std::streamoff>(offset));
                             const auto want =
                                 static_cast<std::streamsize>(std::min(length, sizeof buf));
                             in->read(buf, want);
                             const auto got = in->gcount();
                             if (got <= 0) return false;
                             return sink.write(buf, static_cast<std::size_t>(got));
                           });
}

}  // namespace reorient::api
