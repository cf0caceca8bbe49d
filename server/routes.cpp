#include "server/routes.h"

#include <regex>

#include "server/handlers.h"

namespace reorient::api {

const std::vector<Route>& routes() {
  using A = Access;
  static const std::vector<Route> table = {
      {"GET", "/api/health", A::kPublic, get_health},
      {"GET", "/api/version", A::kRead, get_version},
      {"GET", "/api/kinds", A::kRead, get_kinds},
      {"GET", "/api/presets", A::kRead, list_presets},
      {"GET", "/api/jobs", A::kRead, list_jobs},
      {"POST", "/api/jobs", A::kWrite, submit_job},
      {"GET", "/api/jobs/{id}", A::kRead, get_job},
      {"DELETE", "/api/jobs/{id}", A::kWrite, delete_job},
      {"POST", "/api/jobs/{id}/cancel", A::kWrite, cancel_job},
      {"POST", "/api/jobs/{id}/resume", A::kWrite, resume_job},
      {"POST", "/api/jobs/{id}/controls", A::kWrite, send_control},
      {"GET", "/api/jobs/{id}/metrics", A::kRead, get_metrics},
      {"GET", "/api/jobs/{id}/events", A::kRead, stream_events},
      {"GET", "/api/jobs/{id}/log", A::kRead, get_log},
      {"GET", "/api/jobs/{id}/artifacts", A::kRead, list_artifacts},
      {"GET", "/api/jobs/{id}/artifacts/{path}", A::kRead, get_artifact},
      {"GET", "/api/jobs/{id}/snapshots", A::kRead, list_snapshots},
      {"GET", "/api/jobs/{id}/clouds/{sid}", A::kRead, get_cloud},
      {"GET", "/api/jobs/{id}/frames/latest", A::kRead, get_latest_frame},
      {"GET", "/", A::kPublic, get_dashboard},
      {"GET", "/assets/{path}", A::kPublic, get_dashboard_asset},
      {"GET", "/{file}", A::kPublic, get_dashboard_file},
  };
  return table;
}

std::string route_regex(const std::string& t) {
  std::string out;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const char c = t[i];
    if (c == '{') {
      const auto close = t.find('}', i);
      const std::string name = t.substr(i + 1, close - i - 1);
      if (name == "path")
        out += "(.+)";
      else if (name == "file")
        out += R"(([^/]+\.[A-Za-z0-9]+))";
      else
        out += "([^/]+)";
      i = close;
    } else if (std::string("\\^$.|?*+()[]").find(c) != std::string::npos) {
      out += '\\';
      out += c;
    } else {
      out += c;
    }
  }
  return out;
}

const Route* match_route(const std::string& method, const std::string& path, std::string* allow) {
  static const std::vector<std::regex> compiled = [] {
    std::vector<std::regex> v;
    for (const auto& r : routes()) v.emplace_back(route_regex(r.path));
    return v;
  }();
  const std::string m = method == "HEAD" ? "GET" : method;
  const auto& table = routes();
  allow->clear();
  for (std::size_t i = 0; i < table.size(); ++i) {
    if (!std::regex_match(path, compiled[i])) continue;
    if (m == table[i].method) return &table[i];
    const std::string meth = table[i].method;
    if (allow->find(meth) == std::string::npos) *allow += (allow->empty() ? "" : ", ") + meth;
  }
  if (allow->find("GET") != std::string::npos) *allow += ", HEAD";
  return nullptr;
}

}  // namespace reorient::api
