// Job lifecycle on a real server: cancel (cooperative and after the grace period), the FIFO
// queue, a server killed mid-job (re-attach, or interrupted + resume).
#include "server/process.h"
#include "tests/server/server_fixture.h"

namespace reorient::testing {
namespace {

json gated_spec(const MeshGate& gate, int points = 500) {
  return {{"kind", "assets.sample"},
          {"config", {{"mesh_path", gate.path().string()}, {"num_points", points}}}};
}

pid_t job_pid(httplib::Client& c, std::int64_t id) {
  pid_t pid = -1;
  wait_until(
      [&] {
        const json j = get_json(c, "/api/jobs/" + std::to_string(id));
        if (j.is_object() && j["pid"].is_number()) pid = j["pid"].get<pid_t>();
        return pid > 0;
      },
      20);
  return pid;
}

std::vector<std::string> event_ids(int port, std::int64_t id, double timeout_s) {
  std::vector<std::string> ids;
  for (const auto& e :
       read_events(port, "/api/jobs/" + std::to_string(id) + "/events", 100000, timeout_s))
    ids.push_back(e.id);
  return ids;
}

TEST(ServerLifecycle, CancelOfAStuckJobKillsItAfterTheGracePeriod) {
  const fs::path d = temp_dir("cancel_kill");
  ServerProcess server(d / "data", {"--grace", "1"});
  auto c = server.client();
  MeshGate gate(d / "never.obj");  // never fed: the job cannot react to SIGTERM
  const auto id = submit(c, gated_spec(gate));
  ASSERT_TRUE(wait_state(c, id, "running"));
  const pid_t pid = job_pid(c, id);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_until(
      [&] {
        return read_file(d / "data/runs" / std::to_string(id) / "log.txt").find("attempt 0") !=
               std::string::npos;
      },
      20));
  const auto t0 = Clock::now();
  auto r = c.Post(("/api/jobs/" + std::to_string(id) + "/cancel").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  EXPECT_EQ(json::parse(r->body)["cancel_requested"], true);
  ASSERT_TRUE(wait_state(c, id, "cancelled", 10));
  const double took = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_GE(took, 0.9);
  EXPECT_LT(took, 8.0);
  EXPECT_FALSE(pid_alive(pid));
  const json job = get_json(c, "/api/jobs/" + std::to_string(id));
  EXPECT_EQ(job["signal"], SIGKILL);
  EXPECT_NE(job["error"].get<std::string>().find("grace"), std::string::npos);
  // Cancelling again is a conflict; the job can be resumed.
  r = c.Post(("/api/jobs/" + std::to_string(id) + "/cancel").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 409);
  fs::remove_all(d);
}

// The server's per-job limits: a job past one ends `failed` naming it, and the server (and
// the next job) go on.
TEST(ServerLimits, RunawayJobsAreStoppedAtTheirLimitsAndTheServerStaysHealthy) {
  const fs::path d = temp_dir("limits");
  auto error_of = [](httplib::Client& c, std::int64_t id) {
    const json job = get_json(c, "/api/jobs/" + std::to_string(id));
    return job["error"].is_string() ? job["error"].get<std::string>() : std::string();
  };
  {  // wall time: a job stuck in open() (never fed) cannot stop itself; SIGKILL after the grace
    ServerProcess server(d / "data_wall", {"--job-wall", "1", "--grace", "1"});
    auto c = server.client();
    MeshGate gate(d / "never.obj");
    const auto t0 = Clock::now();
    const auto id = submit(c, gated_spec(gate));
    ASSERT_TRUE(wait_state(c, id, "failed", 20));
    const double took = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_GE(took, 1.0);
    EXPECT_LT(took, 12.0);
    EXPECT_NE(error_of(c, id).find("wall-time limit of 1 s"), std::string::npos) << error_of(c, id);
    EXPECT_EQ(get_json(c, "/api/health")["status"], "ok");
  }
  {  // disk: a million points as an ASCII PLY (tens of MiB) against a 1 MiB limit
    ServerProcess server(d / "data_disk", {"--job-disk", "1"});
    auto c = server.client();
    const auto id = submit(c, {{"kind", "assets.sample"},
                               {"config", {{"num_points", 1000000}, {"ply_format", "ascii"}}}});
    ASSERT_TRUE(wait_state(c, id, "failed", 60));
    EXPECT_NE(error_of(c, id).find("disk limit of 1 MiB"), std::string::npos) << error_of(c, id);
    EXPECT_LT(directory_bytes(d / "data_disk/runs" / std::to_string(id)), 4u << 20);
    EXPECT_EQ(get_json(c, "/api/health")["status"], "ok");
    // a job within the limit still runs
    const auto ok = submit(c, {{"kind", "assets.sample"}, {"config", {{"num_points", 100}}}});
    EXPECT_TRUE(wait_state(c, ok, "succeeded", 60)) << error_of(c, ok);
  }
  {  // memory: a billion envs' state allocated up front, against 4 GiB of address space
    ServerProcess server(d / "data_mem", {"--job-memory", "4096"});
    auto c = server.client();
    const auto id = submit(c, {{"kind", "ppo.classic"}, {"config", {{"env", {{"num_envs", 1000000000}}}}}});
    ASSERT_TRUE(wait_state(c, id, "failed", 120));
    const std::string e = error_of(c, id);
    EXPECT_NE(e.find("out of memory"), std::string::npos) << e;
    EXPECT_NE(e.find("4096 MiB"), std::string::npos) << e;
    EXPECT_EQ(get_json(c, "/api/health")["status"], "ok");
  }
  fs::remove_all(d);
}

// A spec's "limits" lower the server's maxima for its job (never raise them), and a server
// without maxima takes whatever a job asks for.
TEST(ServerLimits, AJobMayLowerTheServersLimitsButNotRaiseThem) {
  const fs::path d = temp_dir("job_limits");
  auto error_of = [](httplib::Client& c, std::int64_t id) {
    const json job = get_json(c, "/api/jobs/" + std::to_string(id));
    return job["error"].is_string() ? job["error"].get<std::string>() : std::string();
  };
  {
    ServerProcess server(d / "data_max", {"--job-wall", "30", "--job-disk", "100", "--grace", "1"});
    auto c = server.client();
    // Above the maxima: refused at submission, every field named at once.
    json spec = {{"kind", "assets.sample"},
                 {"config", {{"num_points", 100}}},
                 {"limits", {{"wall_s", 60}, {"disk_mb", 200}}}};
    auto r = c.Post("/api/jobs", spec.dump(), "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 422) << r->body;
    const json body = json::parse(r->body);
    ASSERT_EQ(body["errors"].size(), 2u) << r->body;
    EXPECT_EQ(body["errors"][0]["field"], "limits.wall_s");
    EXPECT_NE(body["errors"][0]["detail"].get<std::string>().find("30 s (--job-wall)"),
              std::string::npos) << r->body;
    EXPECT_EQ(body["errors"][1]["field"], "limits.disk_mb");
    // A malformed value is a config error of that field.
    spec["limits"] = {{"wall_s", -1}};
    r = c.Post("/api/jobs", spec.dump(), "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 422) << r->body;
    EXPECT_NE(r->body.find("limits.wall_s"), std::string::npos) << r->body;
    spec["limits"] = {{"cpu_s", 1}};
    r = c.Post("/api/jobs", spec.dump(), "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 422) << r->body;
    EXPECT_NE(r->body.find("limits.cpu_s"), std::string::npos) << r->body;
    // Lower: the job's own wall time stops it (a stuck job, as above), named as its own.
    MeshGate gate(d / "never.obj");
    json stuck = gated_spec(gate);
    stuck["limits"] = {{"wall_s", 1}};
    const auto t0 = Clock::now();
    const auto id = submit(c, stuck);
    ASSERT_TRUE(wait_state(c, id, "failed", 20));
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 12.0);
    EXPECT_NE(error_of(c, id).find("wall-time limit of 1 s (limits.wall_s)"), std::string::npos)
        << error_of(c, id);
    // The stored spec keeps what the user wrote.
    EXPECT_EQ(get_json(c, "/api/jobs/" + std::to_string(id))["spec"]["limits"]["wall_s"], 1.0);
    // And a job's own disk limit below the server's 100 MiB.
    const auto big = submit(c, {{"kind", "assets.sample"},
                                {"config", {{"num_points", 1000000}, {"ply_format", "ascii"}}},
                                {"limits", {{"disk_mb", 1}}}});
    ASSERT_TRUE(wait_state(c, big, "failed", 60));
    EXPECT_NE(error_of(c, big).find("disk limit of 1 MiB (limits.disk_mb)"), std::string::npos)
        << error_of(c, big);
    EXPECT_EQ(get_json(c, "/api/health")["status"], "ok");
  }
  {  // No maxima: the job's memory limit applies as asked.
    ServerProcess server(d / "data_none");
    auto c = server.client();
    const auto id = submit(c, {{"kind", "ppo.classic"},
                               {"config", {{"env", {{"num_envs", 1000000000}}}}},
                               {"limits", {{"memory_mb", 4096}}}});
    ASSERT_TRUE(wait_state(c, id, "failed", 120));
    const std::string e = error_of(c, id);
    EXPECT_NE(e.find("out of memory"), std::string::npos) << e;
    EXPECT_NE(e.find("4096 MiB"), std::string::npos) << e;
  }
  fs::remove_all(d);
}

TEST(JobLimits, TheJobsOwnValueWinsOnlyBelowTheServers) {
  JobLimits server;
  server.wall_s = 30;
  server.disk_mb = 100;
  JobLimits job;
  job.wall_s = 10;
  job.disk_mb = 0;
  job.memory_mb = 512;
  const EffectiveLimits e = effective_limits(server, job);
  EXPECT_EQ(e.limits.wall_s, 10);
  EXPECT_EQ(e.wall_from, "limits.wall_s");
  EXPECT_EQ(e.limits.disk_mb, 100);
  EXPECT_EQ(e.disk_from, "--job-disk");
  EXPECT_EQ(e.limits.memory_mb, 512);  // the server sets none
  EXPECT_EQ(e.memory_from, "limits.memory_mb");
  EXPECT_NO_THROW(check_job_limits(server, job));
  job.wall_s = 31;
  EXPECT_THROW(check_job_limits(server, job), ConfigError);
  EXPECT_EQ(effective_limits(server, job).limits.wall_s, 30);  // never above the maximum
}

TEST(ServerLifecycle, CancelledJobStopsCooperativelyBeforeTheGracePeriod) {
  const fs::path d = temp_dir("cancel_coop");
  ServerProcess server(d / "data", {"--grace", "30"});
  auto c = server.client();
  MeshGate gate(d / "cube.obj");
  const auto id = submit(c, gated_spec(gate));
  ASSERT_TRUE(wait_state(c, id, "running"));
  const pid_t pid = job_pid(c, id);
  ASSERT_TRUE(wait_until(
      [&] {
        return read_file(d / "data/runs" / std::to_string(id) / "log.txt").find("attempt 0") !=
               std::string::npos;
      },
      20));
  const auto t0 = Clock::now();
  auto r = c.Post(("/api/jobs/" + std::to_string(id) + "/cancel").c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202);
  // The job notices the request (SIGTERM) once its blocking read returns.
  ASSERT_TRUE(wait_until(
      [&] { return get_json(c, "/api/jobs/" + std::to_string(id))["cancel_requested"] == true; },
      5));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_TRUE(gate.feed());
  ASSERT_TRUE(wait_state(c, id, "cancelled", 20));
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 20.0);
  const json job = get_json(c, "/api/jobs/" + std::to_string(id));
  EXPECT_EQ(job["exit_status"], 1);
  EXPECT_TRUE(job["signal"].is_null());
  EXPECT_TRUE(wait_until([&] { return !pid_alive(pid); }, 5));
  EXPECT_FALSE(fs::exists(d / "data/runs" / std::to_string(id) / "artifacts/cloud.ply"));
  fs::remove_all(d);
}

TEST(ServerLifecycle, QueueRunsJobsFirstInFirstOutAndCancelsQueuedJobsAtOnce) {
  const fs::path d = temp_dir("queue");
  ServerProcess server(d / "data", {"--max-jobs", "1"});
  auto c = server.client();
  MeshGate gate(d / "cube.obj");
  const auto blocker = submit(c, gated_spec(gate));
  ASSERT_TRUE(wait_state(c, blocker, "running"));
  std::vector<std::int64_t> queued;
  for (int i = 0; i < 3; ++i)
    queued.push_back(submit(c, {{"kind", "assets.sample"}, {"config", {{"num_points", 100}}}}));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  for (auto id : queued) EXPECT_EQ(job_state(c, id), "queued");
  auto r = c.Post(("/api/jobs/" + std::to_string(queued[1]) + "/cancel").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(job_state(c, queued[1]), "cancelled");
  ASSERT_TRUE(gate.feed());
  ASSERT_TRUE(wait_state(c, queued[2], "succeeded"));
  EXPECT_EQ(job_state(c, queued[0]), "succeeded");
  const json a = get_json(c, "/api/jobs/" + std::to_string(queued[0]));
  const json b = get_json(c, "/api/jobs/" + std::to_string(queued[2]));
  EXPECT_LE(a["finished_at"].get<double>(), b["started_at"].get<double>());  // one at a time
  EXPECT_TRUE(get_json(c, "/api/jobs/" + std::to_string(queued[1]))["started_at"].is_null());
  fs::remove_all(d);
}

TEST(ServerLifecycle, AJobSurvivesAServerCrashAndIsReattached) {
  const fs::path d = temp_dir("reattach");
  auto server = std::make_unique<ServerProcess>(d / "data");
  auto c = server->client();
  MeshGate gate(d / "cube.obj");
  const auto id = submit(c, gated_spec(gate, 800));
  ASSERT_TRUE(wait_state(c, id, "running"));
  const pid_t pid = job_pid(c, id);
  ASSERT_TRUE(wait_until(
      [&] {
        return read_file(d / "data/runs" / std::to_string(id) / "log.txt").find("attempt 0") !=
               std::string::npos;
      },
      20));
  const auto before = event_ids(server->port(), id, 1.5);
  ASSERT_GE(before.size(), 2u);

  server->kill9();
  ASSERT_TRUE(pid_alive(pid)) << "the job must outlive the server";
  server->start();
  auto c2 = server->client();
  EXPECT_EQ(job_state(c2, id), "running");
  EXPECT_EQ(get_json(c2, "/api/health")["scheduler"]["reattached"], 1);

  ASSERT_TRUE(gate.feed());
  ASSERT_TRUE(wait_state(c2, id, "succeeded"));
  EXPECT_TRUE(wait_until([&] { return !pid_alive(pid); }, 5));
  const json job = get_json(c2, "/api/jobs/" + std::to_string(id));
  EXPECT_EQ(job["exit_status"], 0);  // recorded by the job process itself
  const auto after = event_ids(server->port(), id, 10);
  ASSERT_GT(after.size(), before.size());
  for (std::size_t i = 0; i < before.size(); ++i) EXPECT_EQ(after[i], before[i]);
  // Every metric row of the run directory is in the store and vice versa.
  const std::string csv = read_file(d / "data/runs" / std::to_string(id) / "metrics.csv");
  const auto csv_rows = std::count(csv.begin(), csv.end(), '\n') - 1;
  const json m = get_json(c2, "/api/jobs/" + std::to_string(id) + "/metrics");
  EXPECT_EQ(static_cast<long>(m["metrics"].size()), static_cast<long>(csv_rows));
  fs::remove_all(d);
}

TEST(ServerLifecycle, AJobThatDiedWithTheServerIsInterruptedAndResumable) {
  const fs::path d = temp_dir("interrupt");
  auto server = std::make_unique<ServerProcess>(d / "data");
  auto c = server->client();
  MeshGate gate(d / "cube.obj");
  const auto id = submit(c, gated_spec(gate, 700));
  ASSERT_TRUE(wait_state(c, id, "running"));
  const pid_t pid = job_pid(c, id);
  const auto before = event_ids(server->port(), id, 1.0);
  server->kill9();
  ::kill(pid, SIGKILL);
  ASSERT_TRUE(wait_until([&] { return !pid_alive(pid); }, 5));

  server->start();
  auto c2 = server->client();
  const json job = get_json(c2, "/api/jobs/" + std::to_string(id));
  EXPECT_EQ(job["state"], "interrupted");
  EXPECT_NE(job["error"].get<std::string>().find("resume"), std::string::npos);
  const auto after = event_ids(server->port(), id, 10);
  ASSERT_EQ(after.size(), before.size() + 1);  // + the interrupted state
  for (std::size_t i = 0; i < before.size(); ++i) EXPECT_EQ(after[i], before[i]);

  gate.make_regular();
  auto r = c2.Post(("/api/jobs/" + std::to_string(id) + "/resume").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  ASSERT_TRUE(wait_state(c2, id, "succeeded"));
  const json done = get_json(c2, "/api/jobs/" + std::to_string(id));
  EXPECT_EQ(done["attempt"], 1);
  EXPECT_EQ(done["summary"]["num_points"], 700);
  r = c2.Post(("/api/jobs/" + std::to_string(id) + "/resume").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 409);  // a succeeded job is not resumable
  fs::remove_all(d);
}

}  // namespace
}  // namespace reorient::testing
