// api/openapi.yaml and the server's route table describe the same API: every route the server
// registers is documented and every documented operation is served.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <string>

#include "server/routes.h"

namespace reorient {
namespace {

// The operations of an OpenAPI document's `paths:` section, read line by line: a path is a key
// indented two spaces, its operations keys indented four spaces.
std::set<std::string> documented_operations(const std::string& file) {
  std::ifstream in(file);
  std::set<std::string> ops;
  std::string line, path;
  bool in_paths = false;
  const std::regex path_key(R"(^  (/[^:]*):\s*$)");
  const std::regex op_key(R"(^    (get|put|post|delete|patch|head|options):\s*$)");
  std::smatch m;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] != ' ' && line[0] != '#') in_paths = line.rfind("paths:", 0) == 0;
    if (!in_paths) continue;
    if (std::regex_match(line, m, path_key)) {
      path = m[1];
    } else if (std::regex_match(line, m, op_key) && !path.empty()) {
      std::string method = m[1];
      for (char& c : method) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      ops.insert(method + " " + path);
    }
  }
  return ops;
}

TEST(OpenApi, DocumentsExactlyTheRoutesTheServerRegisters) {
  const auto documented =
      documented_operations(std::string(REORIENT_SOURCE_DIR) + "/api/openapi.yaml");
  ASSERT_FALSE(documented.empty()) << "no operations found in api/openapi.yaml";
  std::set<std::string> served;
  for (const auto& r : api::routes()) served.insert(std::string(r.method) + " " + r.path);
  for (const auto& op : served) EXPECT_TRUE(documented.count(op)) << "undocumented: " << op;
  for (const auto& op : documented) EXPECT_TRUE(served.count(op)) << "not served: " << op;
  // The endpoints of the design document are all there.
  for (const char* op :
       {"GET /api/health", "GET /api/version", "GET /api/kinds", "POST /api/jobs", "GET /api/jobs",
        "GET /api/jobs/{id}", "POST /api/jobs/{id}/cancel", "POST /api/jobs/{id}/resume",
        "DELETE /api/jobs/{id}", "GET /api/jobs/{id}/metrics", "GET /api/jobs/{id}/events",
        "GET /api/jobs/{id}/log", "GET /api/jobs/{id}/artifacts",
        "GET /api/jobs/{id}/artifacts/{path}", "GET /api/jobs/{id}/clouds/{sid}",
        "GET /api/jobs/{id}/frames/latest", "GET /"})
    EXPECT_TRUE(served.count(op)) << op;
}

TEST(OpenApi, RouteTemplatesMatchTheirOwnInstancesAndNothingElse) {
  std::string allow;
  const api::Route* r =
      api::match_route("GET", "/api/jobs/12/artifacts/checkpoints/latest.pt", &allow);
  ASSERT_NE(r, nullptr);
  EXPECT_STREQ(r->path, "/api/jobs/{id}/artifacts/{path}");
  r = api::match_route("HEAD", "/api/jobs/12", &allow);
  ASSERT_NE(r, nullptr);
  EXPECT_STREQ(r->path, "/api/jobs/{id}");
  EXPECT_EQ(api::match_route("PUT", "/api/jobs/12", &allow), nullptr);
  EXPECT_NE(allow.find("GET"), std::string::npos);
  EXPECT_NE(allow.find("DELETE"), std::string::npos);
  EXPECT_EQ(api::match_route("GET", "/api/jobs/12/cancel", &allow), nullptr);
  EXPECT_EQ(allow, "POST");
  EXPECT_EQ(api::match_route("GET", "/api/unknown", &allow), nullptr);
  EXPECT_EQ(allow, "");
  r = api::match_route("GET", "/favicon.ico", &allow);
  ASSERT_NE(r, nullptr);
  EXPECT_STREQ(r->path, "/{file}");
  EXPECT_EQ(api::match_route("GET", "/api/jobs/1/clouds/2/3", &allow), nullptr);
  // Every template's regex accepts the template with its parameters filled in.
  for (const auto& route : api::routes()) {
    std::string path = route.path;
    path = std::regex_replace(path, std::regex(R"(\{file\})"), "favicon.ico");
    path = std::regex_replace(path, std::regex(R"(\{path\})"), "a/b.png");
    path = std::regex_replace(path, std::regex(R"(\{[a-z]+\})"), "7");
    EXPECT_TRUE(std::regex_match(path, std::regex(api::route_regex(route.path)))) << path;
  }
}

}  // namespace
}  // namespace reorient
