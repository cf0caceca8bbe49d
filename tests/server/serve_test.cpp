// `reorient serve` itself: the dashboard bundle, one server per data directory, option errors.
#include <array>
#include <cstdio>

#include "tests/server/server_fixture.h"

namespace reorient::testing {
namespace {

int exit_status(const std::string& args, std::string* output) {
  FILE* p = ::popen((std::string(REORIENT_BINARY) + " " + args + " 2>&1").c_str(), "r");
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) output->append(buf.data(), n);
  const int st = ::pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

TEST(Serve, ServesTheBuiltDashboardWithItsContentTypes) {
  const fs::path d = temp_dir("web");
  write_file_atomic(d / "web/index.html", "<!doctype html><title>dash</title>");
  write_file_atomic(d / "web/assets/index-abc123.js", "console.log(1)");
  write_file_atomic(d / "web/assets/index-abc123.css", "body{}");
  write_file_atomic(d / "web/favicon.svg", "<svg/>");
  write_file_atomic(d / "secret.txt", "no");
  ServerProcess server(d / "data", {"--web", (d / "web").string()});
  auto c = server.client();
  auto r = c.Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, "<!doctype html><title>dash</title>");
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(r->get_header_value("Cache-Control"), "no-cache");
  r = c.Get("/assets/index-abc123.js");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/javascript; charset=utf-8");
  EXPECT_NE(r->get_header_value("Cache-Control").find("immutable"), std::string::npos);
  r = c.Get("/assets/index-abc123.css");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/css; charset=utf-8");
  r = c.Get("/favicon.svg");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/svg+xml");
  for (const char* bad :
       {"/assets/missing.js", "/assets/%2e%2e/%2e%2e/secret.txt", "/missing.png", "/assets/"}) {
    r = c.Get(bad);
    ASSERT_TRUE(r) << bad;
    EXPECT_EQ(r->status, 404) << bad;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json") << bad;
  }
  fs::remove_all(d);
}

TEST(Serve, ListsThePresetsOfItsConfigsDirectory) {
  const fs::path d = temp_dir("presets");
  write_file_atomic(d / "configs/b_sample.json",
                    R"({"kind": "assets.sample", "config": {"num_points": 64}})");
  write_file_atomic(d / "configs/a_broken.json",
                    R"({"kind": "assets.sample", "config": {"x": 1}})");
  write_file_atomic(d / "configs/notes.txt", "not a preset");
  ServerProcess server(d / "data", {"--configs", (d / "configs").string()});
  auto c = server.client();
  const json p = get_json(c, "/api/presets");
  ASSERT_EQ(p["presets"].size(), 2u) << p;
  EXPECT_EQ(p["presets"][0]["name"], "a_broken");
  EXPECT_NE(p["presets"][0]["error"].get<std::string>().find("config.x"), std::string::npos);
  EXPECT_EQ(p["presets"][1]["name"], "b_sample");
  EXPECT_EQ(p["presets"][1]["spec"]["config"]["num_points"], 64);
  fs::remove_all(d);
}

TEST(Serve, FallsBackToTheEmbeddedPageWithoutABundle) {
  const fs::path d = temp_dir("noweb");
  ServerProcess server(d / "data", {"--web", (d / "nothing").string()});
  auto c = server.client();
  auto r = c.Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_NE(r->body.find("/api/kinds"), std::string::npos);
  r = c.Get("/assets/app.js");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  fs::remove_all(d);
}

TEST(Serve, OneServerPerDataDirectoryAndClearOptionErrors) {
  const fs::path d = temp_dir("lock");
  ServerProcess server(d / "data");
  std::string out;
  EXPECT_EQ(exit_status("serve --port 0 --data " + (d / "data").string(), &out), 1) << out;
  EXPECT_NE(out.find("another reorient server"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(exit_status("serve --port 0 --grace -1", &out), 2) << out;
  EXPECT_NE(out.find("--grace"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(exit_status("serve --port 0 --public-read", &out), 2) << out;
  EXPECT_NE(out.find("--public-read"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(exit_status("serve --port 0 --max-streams 0", &out), 2) << out;
  out.clear();
  EXPECT_EQ(exit_status("run --job 1", &out), 2) << out;
  EXPECT_NE(out.find("--data"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(exit_status("run --job 99 --data " + (d / "data").string(), &out), 2) << out;
  EXPECT_NE(out.find("no job 99"), std::string::npos) << out;
  // The server is unaffected.
  auto c = server.client();
  auto r = c.Get("/api/health");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  fs::remove_all(d);
}

}  // namespace
}  // namespace reorient::testing
