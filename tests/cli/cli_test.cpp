// End-to-end tests of the `reorient` binary: the commands a user types.
// Engine headers (Eigen) before httplib.h: it pulls in <resolv.h>, whose `_res` macro breaks
// Eigen's parameter names.
#include "engine/core/config.h"
#include "engine/core/fs.h"
#include "engine/geometry/ply.h"

#include <gtest/gtest.h>
#include <httplib.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>

namespace reorient {
namespace {

namespace fs = std::filesystem;

struct Result {
  int status;
  std::string output;  // stdout + stderr
};

Result run(const std::string& args) {
  const std::string cmd = std::string(REORIENT_BINARY) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int st = pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("reorient_cli_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(Cli, VersionAndHelp) {
  Result v = run("version");
  ASSERT_EQ(v.status, 0) << v.output;
  EXPECT_EQ(json::parse(v.output)["name"], "reorient");
  for (const char* cmd : {"serve", "run", "kinds", "bench", "version"}) {
    Result h = run(std::string(cmd) + " --help");
    EXPECT_EQ(h.status, 0) << cmd << ": " << h.output;
    EXPECT_NE(h.output.find("usage"), std::string::npos) << cmd;
  }
  EXPECT_EQ(run("frobnicate").status, 2);
  EXPECT_EQ(run("run --bogus x").status, 2);
}

TEST(Cli, KindsListsAssetsSampleWithSchema) {
  Result k = run("kinds");
  ASSERT_EQ(k.status, 0) << k.output;
  const json all = json::parse(k.output);
  bool found = false;
  for (const auto& kind : all)
    if (kind["kind"] == "assets.sample") {
      found = true;
      EXPECT_EQ(kind["schema"]["type"], "object");
      EXPECT_TRUE(kind["defaults"].contains("num_points"));
    }
  EXPECT_TRUE(found);
}

TEST(Cli, RunAssetsSampleWritesTheRunDirectory) {
  const fs::path d = temp_dir("run");
  write_file_atomic(d / "spec.json", R"({"kind":"assets.sample","config":{"object":"pear"}})");
  Result r = run("run " + (d / "spec.json").string() + " --set config.num_points=500 --set config.seed=3 --out " +
                 (d / "out").string());
  ASSERT_EQ(r.status, 0) << r.output;
  const json spec = json::parse(read_file(d / "out/spec.json"));
  EXPECT_EQ(spec["config"]["num_points"], 500);
  EXPECT_EQ(spec["config"]["object"], "pear");
  EXPECT_EQ(json::parse(read_file(d / "out/summary.json"))["status"], "succeeded");
  EXPECT_EQ(read_file(d / "out/metrics.csv").rfind("step,name,value,wall_time", 0), 0u);
  const PointCloud c = read_ply(d / "out/artifacts/cloud.ply");
  EXPECT_EQ(c.size(), 500u);
  EXPECT_TRUE(fs::exists(d / "out/artifacts/preview.png"));
  fs::remove_all(d);
}

// The paper's policy from the command line: 2 iterations of 4 envs on the shipped encoder.
TEST(Cli, RunTrainsTheOursPolicy) {
  const fs::path d = temp_dir("ours");
  const std::string enc =
      (fs::path(REORIENT_SOURCE_DIR) / "models/encoder_small/encoder.pt").string();
  write_file_atomic(d / "spec.json", R"({"kind":"policy.train","config":{"method":"ours",)"
                                     R"("encoder":{"checkpoint":")" + enc + R"("},)"
                                     R"("env":{"num_envs":4,"actor_layout":"proprio",)"
                                     R"("task":{"episode_length":10}},)"
                                     R"("ppo":{"policy":{"actor_hidden":[16],"critic_hidden":[16]},)"
                                     R"("runner":{"iterations":2,"num_steps_per_env":4}}}})");
  Result r = run("run " + (d / "spec.json").string() + " --out " + (d / "out").string());
  ASSERT_EQ(r.status, 0) << r.output;
  const json summary = json::parse(read_file(d / "out/summary.json"));
  EXPECT_EQ(summary["status"], "succeeded");
  EXPECT_EQ(summary["method"], "ours");
  EXPECT_EQ(summary["iterations"], 2);
  EXPECT_TRUE(fs::exists(d / "out/artifacts/policy.pt"));
  // A wrong encoder path fails before training, naming the file.
  Result bad = run("run " + (d / "spec.json").string() + " --set config.encoder.checkpoint=" +
                   (d / "nope.pt").string() + " --out " + (d / "bad").string());
  EXPECT_EQ(bad.status, 1) << bad.output;
  EXPECT_NE(bad.output.find("nope.pt"), std::string::npos) << bad.output;
  fs::remove_all(d);
}

// `run --nproc 2`: two ranks of one data-parallel policy.train (engine/learn/collective.h).
// They end with the same parameters; rank 0 alone writes checkpoints and the curriculum's
// evaluations, rank 1 its own folder. Kinds that do not train data-parallel are refused.
TEST(Cli, RunNprocTrainsOnePolicyOverTwoRanks) {
  const fs::path d = temp_dir("nproc");
  write_file_atomic(d / "spec.json",
                    R"({"kind":"policy.train","config":{"env":{"num_envs":4,)"
                    R"("task":{"episode_length":10}},"eval":{"every":1,"trials":2},)"
                    R"("curriculum":{"stages":[{"goal_sampling":"relative","goal_angle":[0,0],)"
                    R"("advance_at":0.5}]},)"
                    R"("ppo":{"policy":{"actor_hidden":[16],"critic_hidden":[16]},)"
                    R"("runner":{"iterations":3,"num_steps_per_env":4}}}})");
  Result r = run("run " + (d / "spec.json").string() + " --nproc 2 --out " + (d / "out").string());
  ASSERT_EQ(r.status, 0) << r.output;
  const json s0 = json::parse(read_file(d / "out/summary.json"));
  const json s1 = json::parse(read_file(d / "out/rank1/summary.json"));
  EXPECT_EQ(s0["status"], "succeeded");
  EXPECT_EQ(s1["status"], "succeeded");
  EXPECT_EQ(s0["world_size"], 2);
  EXPECT_EQ(s1["rank"], 1);
  ASSERT_TRUE(s0["parameter_sums"].is_array()) << s0.dump();
  EXPECT_EQ(s0["parameter_sums"], s1["parameter_sums"]);
  // Rank 0's evaluation moved the curriculum on; rank 1 followed it.
  EXPECT_EQ(s0["curriculum"]["stage"], 1);
  EXPECT_EQ(s1["curriculum"]["stage"], 1);
  EXPECT_TRUE(s0.contains("final_eval"));
  EXPECT_FALSE(s1.contains("final_eval"));
  EXPECT_TRUE(fs::exists(d / "out/artifacts/policy.pt"));
  EXPECT_FALSE(fs::exists(d / "out/rank1/artifacts/policy.pt"));
  EXPECT_TRUE(fs::exists(d / "out/rank1/stderr.log"));

  write_file_atomic(d / "sample.json", R"({"kind":"assets.sample","config":{}})");
  Result other = run("run " + (d / "sample.json").string() + " --nproc 2 --out " +
                     (d / "sample").string());
  EXPECT_EQ(other.status, 2) << other.output;
  EXPECT_NE(other.output.find("assets.sample does not train data-parallel"), std::string::npos)
      << other.output;
  fs::remove_all(d);
}

// A rank that dies takes the run down: the launcher stops the other rank and exits non-zero,
// naming the rank, instead of leaving rank 0 waiting in its next all-reduce.
TEST(Cli, RunNprocEndsWhenARankDies) {
  const fs::path d = temp_dir("nproc_kill");
  write_file_atomic(d / "spec.json",
                    R"({"kind":"policy.train","config":{"env":{"num_envs":4},)"
                    R"("ppo":{"policy":{"actor_hidden":[16],"critic_hidden":[16]},)"
                    R"("runner":{"iterations":100000,"num_steps_per_env":4}}}})");
  const std::string log = (d / "launcher.log").string();
  const pid_t launcher = fork();
  ASSERT_GE(launcher, 0);
  if (launcher == 0) {
    freopen(log.c_str(), "w", stderr);
    execl(REORIENT_BINARY, REORIENT_BINARY, "run", (d / "spec.json").c_str(), "--nproc", "2",
          "--out", (d / "out").c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Rank 1 is the child whose environment says RANK=1; wait until it trains.
  pid_t rank1 = -1;
  for (int i = 0; i < 600 && rank1 < 0; ++i) {
    usleep(100 * 1000);
    const std::string rank1_log = (d / "out/rank1/log.txt").string();
    if (!fs::exists(rank1_log) || read_file(rank1_log).find("policy.train:") == std::string::npos)
      continue;
    for (const auto& e : fs::directory_iterator("/proc")) {
      const std::string name = e.path().filename().string();
      if (name.find_first_not_of("0123456789") != std::string::npos) continue;
      std::error_code ec;
      const std::string stat = fs::exists(e.path() / "stat", ec) ? read_file(e.path() / "stat") : "";
      const auto close = stat.rfind(')');
      if (close == std::string::npos) continue;
      int ppid = 0;
      char state = 0;
      if (std::sscanf(stat.c_str() + close + 1, " %c %d", &state, &ppid) != 2 || ppid != launcher)
        continue;
      const std::string env = read_file(e.path() / "environ");
      if (env.find(std::string("RANK=1") + '\0') != std::string::npos &&
          env.find("LOCAL_RANK=1") != std::string::npos)
        rank1 = std::stoi(name);
    }
  }
  ASSERT_GT(rank1, 0) << read_file(log);
  kill(rank1, SIGKILL);
  int st = 0;
  pid_t done = 0;
  for (int i = 0; i < 600 && done == 0; ++i) {
    usleep(100 * 1000);
    done = waitpid(launcher, &st, WNOHANG);
  }
  if (done == 0) kill(launcher, SIGKILL), waitpid(launcher, &st, 0);
  ASSERT_NE(done, 0) << "the launcher did not end within 60 s of rank 1's death";
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) != 0);
  const std::string out = read_file(log);
  EXPECT_NE(out.find("rank 1 was killed by signal 9"), std::string::npos) << out;
  fs::remove_all(d);
}

TEST(Cli, InvalidSpecExitsTwoNamingTheField) {
  const fs::path d = temp_dir("bad");
  write_file_atomic(d / "spec.json", R"({"kind":"assets.sample","config":{"num_points":-1}})");
  Result r = run("run " + (d / "spec.json").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("config.num_points"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "out")) << "an invalid spec must not create a run directory";

  write_file_atomic(d / "broken.json", "{\"kind\": ");
  r = run("run " + (d / "broken.json").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("invalid JSON"), std::string::npos) << r.output;

  r = run("run " + (d / "spec.json").string() + " --set config.object=banana --set config.num_points=5");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("config.object"), std::string::npos) << r.output;

  r = run("run " + (d / "missing.json").string());
  EXPECT_EQ(r.status, 2);
  fs::remove_all(d);
}

TEST(Cli, ServeAnswersHealthVersionKindsAndThePage) {
  const fs::path d = temp_dir("serve");
  int out_pipe[2];
  ASSERT_EQ(pipe(out_pipe), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    dup2(out_pipe[1], STDOUT_FILENO);
    close(out_pipe[0]);
    execl(REORIENT_BINARY, REORIENT_BINARY, "serve", "--port", "0", "--data",
          (d / "data").c_str(), nullptr);
    _exit(127);
  }
  close(out_pipe[1]);
  std::string line;
  char ch;
  while (read(out_pipe[0], &ch, 1) == 1 && ch != '\n') line += ch;
  const auto pos = line.find("127.0.0.1:");
  ASSERT_NE(pos, std::string::npos) << line;
  const int port = std::stoi(line.substr(pos + 10));

  httplib::Client cli("127.0.0.1", port);
  cli.set_connection_timeout(5);
  auto h = cli.Get("/api/health");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
  EXPECT_EQ(json::parse(h->body)["status"], "ok");
  auto v = cli.Get("/api/version");
  ASSERT_TRUE(v);
  EXPECT_EQ(json::parse(v->body)["name"], "reorient");
  auto k = cli.Get("/api/kinds");
  ASSERT_TRUE(k);
  EXPECT_TRUE(json::parse(k->body).is_array());
  auto page = cli.Get("/");
  ASSERT_TRUE(page);
  EXPECT_NE(page->body.find("reorient"), std::string::npos);
  auto missing = cli.Get("/api/nope");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(missing->get_header_value("Content-Type"), "application/problem+json");

  kill(pid, SIGTERM);
  int st = 0;
  waitpid(pid, &st, 0);
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  close(out_pipe[0]);
  fs::remove_all(d);
}

TEST(Cli, ServeRefusesANonLoopbackHostWithoutToken) {
  Result r = run("serve --host 0.0.0.0 --port 0");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find("--token"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace reorient
