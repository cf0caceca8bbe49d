// The scripted clients against a real server: the Python client (api/clients/python) and the
// CLI's submit / status / watch / cancel.
#include <array>
#include <cstdio>

#include "engine/geometry/ply.h"
#include "tests/server/server_fixture.h"

namespace reorient::testing {
namespace {

struct Outcome {
  int status;
  std::string output;
};

Outcome run(const std::string& cmd) {
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int st = ::pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

bool have_python() { return run("python3 -c 'import sys; sys.exit(0)'").status == 0; }

std::string cli(const ServerProcess& s, const std::string& args) {
  return std::string(REORIENT_BINARY) + " " + args + " --server " + s.url();
}

TEST(Clients, PythonExampleRunsAJobAndFetchesItsResults) {
  if (!have_python()) GTEST_SKIP() << "python3 is not installed";
  const fs::path d = temp_dir("py_example");
  ServerProcess server(d / "data");
  const Outcome r = run("python3 " + std::string(REORIENT_SOURCE_DIR) +
                        "/api/clients/python/example.py --server " + server.url() +
                        " --set config.num_points=500 --out " + (d / "out").string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("succeeded"), std::string::npos) << r.output;
  EXPECT_EQ(json::parse(read_file(d / "out/job.json"))["state"], "succeeded");
  EXPECT_EQ(read_ply(d / "out/artifacts/cloud.ply").size(), 500u);
  EXPECT_EQ(read_file(d / "out/metrics.csv").rfind("step,name,value,wall_time", 0), 0u);
  fs::remove_all(d);
}

TEST(Clients, PythonClientCoversTheApi) {
  if (!have_python()) GTEST_SKIP() << "python3 is not installed";
  const fs::path d = temp_dir("py_client");
  ServerProcess server(d / "data", {"--grace", "2", "--allow-path", REORIENT_SOURCE_DIR});
  const Outcome r =
      run("python3 " + std::string(REORIENT_SOURCE_DIR) + "/tests/server/python_client_check.py " +
          REORIENT_SOURCE_DIR + " " + server.url() + " " + d.string());
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("ok"), std::string::npos) << r.output;
  fs::remove_all(d);
}

TEST(Clients, CliSubmitStatusWatchCancel) {
  const fs::path d = temp_dir("cli_client");
  ServerProcess server(d / "data", {"--grace", "1"});
  write_file_atomic(d / "spec.json", R"({"kind": "assets.sample", "config": {"object": "pear"}})");

  Outcome r = run(cli(server, "submit " + (d / "spec.json").string() +
                                  " --set config.num_points=300 --name pear300"));
  ASSERT_EQ(r.status, 0) << r.output;
  const auto id = json::parse(r.output)["id"].get<std::int64_t>();
  r = run(cli(server, "watch " + std::to_string(id)));
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("succeeded"), std::string::npos) << r.output;
  r = run(cli(server, "status " + std::to_string(id)));
  ASSERT_EQ(r.status, 0) << r.output;
  const json job = json::parse(r.output);
  EXPECT_EQ(job["name"], "pear300");
  EXPECT_EQ(job["summary"]["num_points"], 300);
  r = run(cli(server, "status"));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("assets.sample"), std::string::npos) << r.output;

  // --watch follows right away; a rejected spec names its field and exits 2.
  r = run(
      cli(server, "submit " + (d / "spec.json").string() + " --set config.num_points=200 --watch"));
  EXPECT_EQ(r.status, 0) << r.output;
  r = run(cli(server, "submit " + (d / "spec.json").string() + " --set config.num_points=0"));
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("config.num_points"), std::string::npos) << r.output;

  // Cancel a job held in `running`; watch reports it with exit status 3.
  MeshGate gate(d / "gate.obj");
  write_file_atomic(d / "gated.json",
                    json({{"kind", "assets.sample"},
                          {"config", {{"mesh_path", gate.path().string()}, {"num_points", 50}}}})
                        .dump());
  r = run(cli(server, "submit " + (d / "gated.json").string()));
  ASSERT_EQ(r.status, 0) << r.output;
  const auto gated = json::parse(r.output)["id"].get<std::int64_t>();
  auto c = server.client();
  ASSERT_TRUE(wait_state(c, gated, "running"));
  r = run(cli(server, "cancel " + std::to_string(gated)));
  EXPECT_EQ(r.status, 0) << r.output;
  r = run(cli(server, "watch " + std::to_string(gated) + " --quiet"));
  EXPECT_EQ(r.status, 3) << r.output;
  EXPECT_NE(r.output.find("cancelled"), std::string::npos) << r.output;

  r = run(cli(server, "watch 9999"));
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("404"), std::string::npos) << r.output;
  r = run(cli(server, "cancel abc"));
  EXPECT_EQ(r.status, 2) << r.output;
  r = run(std::string(REORIENT_BINARY) + " status --server http://127.0.0.1:1");
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("cannot reach"), std::string::npos) << r.output;
  for (const char* cmd : {"submit", "status", "watch", "cancel"}) {
    r = run(std::string(REORIENT_BINARY) + " " + cmd + " --help");
    EXPECT_EQ(r.status, 0) << cmd;
    EXPECT_NE(r.output.find("usage"), std::string::npos) << cmd;
  }
  fs::remove_all(d);
}

}  // namespace
}  // namespace reorient::testing
