// A real training job (a tiny encoder.train) through the server: metrics, cloud snapshots and
// checkpoints in the store, cooperative cancel + resume from the checkpoint, and a server killed
// mid-training that re-attaches without losing a metric row.
#include <set>

#include "engine/geometry/cloud_codec.h"
#include "engine/geometry/ply.h"
#include "tests/server/server_fixture.h"

namespace reorient::testing {
namespace {

json tiny_training(int epochs) {
  return {{"kind", "encoder.train"},
          {"config",
           {{"preset", "small"},
            {"objects", {"peach", "pear"}},
            {"epochs", epochs},
            {"pairs_per_object", 32},
            {"batch_size", 8},
            {"log_every_steps", 1},
            {"snapshot_every_steps", 4},
            {"checkpoint_every_steps", 4},
            {"threads", 1},  // ctest runs two tests at once on two cores
            {"eval",
             {{"pairs_per_object", 16},
              {"occlusion_levels", {0.0}},
              {"every_epochs", 0},
              {"quick_pairs_per_object", 8},
              {"compare_untrained", false}}}}}};
}

std::vector<std::int64_t> metric_ids(httplib::Client& c, std::int64_t id) {
  std::vector<std::int64_t> out;
  const json page = get_json(c, "/api/jobs/" + std::to_string(id) + "/metrics");
  if (!page.is_object()) return out;
  for (const auto& m : page["metrics"]) out.push_back(m["id"].get<std::int64_t>());
  return out;
}

long csv_rows(const fs::path& data, std::int64_t id) {
  const std::string csv = read_file(data / "runs" / std::to_string(id) / "metrics.csv");
  return static_cast<long>(std::count(csv.begin(), csv.end(), '\n')) - 1;
}

bool has_training_kind(httplib::Client& c) {
  for (const auto& k : get_json(c, "/api/kinds"))
    if (k["kind"] == "encoder.train") return true;
  return false;
}

TEST(ServerTraining, MetricsCloudSnapshotsAndCheckpointsOfARealJob) {
  const fs::path d = temp_dir("train");
  ServerProcess server(d / "data");
  auto c = server.client();
  ASSERT_TRUE(has_training_kind(c));
  const auto id = submit(c, tiny_training(2));
  const auto events =
      read_events(server.port(), "/api/jobs/" + std::to_string(id) + "/events", 100000, 150);
  ASSERT_FALSE(events.empty());
  ASSERT_EQ(json::parse(events.back().data)["state"], "succeeded") << events.back().data;
  std::size_t metric_events = 0;
  std::string cloud_url;
  for (const auto& e : events) {
    metric_events += e.type == "metric";
    const json data = json::parse(e.data);
    if (e.type == "snapshot" && data["kind"] == "cloud") cloud_url = data["url"];
  }
  EXPECT_GT(metric_events, 20u);
  EXPECT_EQ(metric_ids(c, id).size(), metric_events);
  EXPECT_EQ(csv_rows(d / "data", id), static_cast<long>(metric_events));

  ASSERT_FALSE(cloud_url.empty()) << "the trainer publishes its training pair as a cloud";
  auto cloud = c.Get(cloud_url.c_str());
  ASSERT_TRUE(cloud);
  ASSERT_EQ(cloud->status, 200) << cloud->body;
  EXPECT_EQ(cloud->get_header_value("Content-Type"), "application/x-reorient-cloud");
  const auto clouds = decode_clouds(cloud->body);
  ASSERT_FALSE(clouds.empty());
  std::size_t points = 0;
  for (const auto& pc : clouds) points += pc.size();
  auto ply = c.Get((cloud_url + "?format=ply").c_str());
  ASSERT_TRUE(ply);
  write_file_atomic(d / "pair.ply", ply->body);
  EXPECT_EQ(read_ply(d / "pair.ply").size(), points);

  const json job = get_json(c, "/api/jobs/" + std::to_string(id));
  ASSERT_TRUE(job["checkpoint"].is_string());
  EXPECT_NE(job["checkpoint"].get<std::string>().find("artifacts/checkpoints/latest.pt"),
            std::string::npos);
  EXPECT_DOUBLE_EQ(job["progress"]["fraction"].get<double>(), 1.0);
  std::set<std::string> names;
  for (const auto& s : job["metrics"]) names.insert(s["name"].get<std::string>());
  EXPECT_TRUE(names.count("loss"));
  fs::remove_all(d);
}

TEST(ServerTraining, CancelledTrainingResumesFromItsCheckpoint) {
  const fs::path d = temp_dir("train_resume");
  ServerProcess server(d / "data", {"--grace", "30"});
  auto c = server.client();
  ASSERT_TRUE(has_training_kind(c));
  const auto id = submit(c, tiny_training(6));
  ASSERT_TRUE(wait_until([&] { return metric_ids(c, id).size() >= 20; }, 120));
  auto r = c.Post(("/api/jobs/" + std::to_string(id) + "/cancel").c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202);
  ASSERT_TRUE(wait_state(c, id, "cancelled", 60));
  json job = get_json(c, "/api/jobs/" + std::to_string(id));
  EXPECT_TRUE(job["signal"].is_null()) << "stopped by itself, not killed";
  ASSERT_TRUE(job["checkpoint"].is_string());
  const auto first = metric_ids(c, id);

  r = c.Post(("/api/jobs/" + std::to_string(id) + "/resume").c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  EXPECT_EQ(json::parse(r->body)["resume_from"], job["checkpoint"]);
  ASSERT_TRUE(wait_state(c, id, "succeeded", 150));
  job = get_json(c, "/api/jobs/" + std::to_string(id));
  EXPECT_EQ(job["attempt"], 1);
  const std::string log = read_file(d / "data/runs" / std::to_string(id) / "log.txt");
  EXPECT_NE(log.find("resumed from"), std::string::npos) << log;
  const auto all = metric_ids(c, id);
  ASSERT_GT(all.size(), first.size());
  for (std::size_t i = 0; i < first.size(); ++i) ASSERT_EQ(all[i], first[i]);
  EXPECT_EQ(csv_rows(d / "data", id), static_cast<long>(all.size()));
  fs::remove_all(d);
}

TEST(ServerTraining, ServerKilledMidTrainingReattachesWithoutLosingMetrics) {
  const fs::path d = temp_dir("train_crash");
  auto server = std::make_unique<ServerProcess>(d / "data");
  auto c = server->client();
  ASSERT_TRUE(has_training_kind(c));
  const auto id = submit(c, tiny_training(6));
  ASSERT_TRUE(wait_until([&] { return metric_ids(c, id).size() >= 10; }, 120));
  const auto before = metric_ids(c, id);
  server->kill9();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  server->start();
  auto c2 = server->client();
  const json health = get_json(c2, "/api/health");
  if (job_state(c2, id) == "running") {
    EXPECT_EQ(health["scheduler"]["reattached"], 1);
  }
  ASSERT_TRUE(wait_state(c2, id, "succeeded", 150));
  const auto after = metric_ids(c2, id);
  ASSERT_GT(after.size(), before.size());
  for (std::size_t i = 0; i < before.size(); ++i) ASSERT_EQ(after[i], before[i]);
  EXPECT_EQ(csv_rows(d / "data", id), static_cast<long>(after.size()));
  EXPECT_EQ(get_json(c2, "/api/jobs/" + std::to_string(id))["exit_status"], 0);
  fs::remove_all(d);
}

/// A tiny run of the paper's policy on the shipped small encoder: 2 iterations of 4 envs.
json tiny_ours(int iterations) {
  return {{"kind", "policy.train"},
          {"config",
           {{"method", "ours"},
            {"encoder",
             {{"checkpoint",
               (fs::path(REORIENT_SOURCE_DIR) / "models/encoder_small/encoder.pt").string()}}},
            {"env",
             {{"num_envs", 4}, {"actor_layout", "proprio"}, {"task", {{"episode_length", 10}}}}},
            {"ppo",
             {{"policy", {{"actor_hidden", {16}}, {"critic_hidden", {16}}}},
              {"runner", {{"iterations", iterations}, {"num_steps_per_env", 4}}}}}}}};
}

// The paper's policy through the server: policy.train with method ours, then policy.eval of
// its checkpoint, whose latent-distance metrics and current/goal cloud pair reach the store.
TEST(ServerTraining, OursPolicyTrainsAndEvaluatesThroughTheServer) {
  const fs::path d = temp_dir("ours");
  ServerProcess server(d / "data");
  auto c = server.client();
  const auto id = submit(c, tiny_ours(2));
  ASSERT_TRUE(wait_state(c, id, "succeeded", 300)) << job_state(c, id);
  const fs::path ckpt = d / "data" / "runs" / std::to_string(id) / "artifacts" / "policy.pt";
  ASSERT_TRUE(fs::exists(ckpt));
  const auto eval_id =
      submit(c, {{"kind", "policy.eval"},
                 {"config",
                  {{"checkpoint", ckpt.string()},
                   {"trials", 2},
                   {"frame_every", 3},
                   {"video_trials", 0},
                   {"env", {{"actor_layout", "proprio"}, {"task", {{"episode_length", 10}}}}}}}});
  ASSERT_TRUE(wait_state(c, eval_id, "succeeded", 300)) << job_state(c, eval_id);
  const std::string base = "/api/jobs/" + std::to_string(eval_id);
  const json snaps = get_json(c, base + "/snapshots?kind=cloud&limit=500")["snapshots"];
  std::set<std::string> names;
  for (const auto& sn : snaps) names.insert(sn["name"].get<std::string>());
  EXPECT_TRUE(names.count("obs_rubiks_cube_current")) << snaps.dump();
  EXPECT_TRUE(names.count("obs_rubiks_cube_goal")) << snaps.dump();
  const json latent = get_json(c, base + "/metrics?name=latent_distance");
  ASSERT_TRUE(latent.is_object()) << latent.dump();
  EXPECT_FALSE(latent["metrics"].empty()) << latent.dump();
}

}  // namespace
}  // namespace reorient::testing
