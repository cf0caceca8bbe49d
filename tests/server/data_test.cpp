// What a job published, served by the server: metrics (JSON, CSV, paging, filters), clouds
// (RCLD and PLY), frames, snapshots, checkpoints and resume. The job's rows are written the way
// a job process writes them (JobWriter) before the server starts on the data directory.
#include <set>
#include <sstream>

#include "engine/geometry/cloud_codec.h"
#include "engine/geometry/ply.h"
#include "server/job_writer.h"
#include "tests/server/server_fixture.h"

namespace reorient::testing {
namespace {

using store::State;

constexpr int kSteps = 2000;
const char* kNames[] = {"loss", "lr", "val/angle_err"};

struct Seeded {
  std::int64_t id = 0, cloud_sid = 0, frame_sid = 0;
  std::string cloud_bytes, frame_bytes, checkpoint;
};

PointCloud make_cloud(std::size_t n, float offset) {
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i)
    c.push_back(Eigen::Vector3f(offset + 0.01f * i, -0.5f, 0.25f),
                Eigen::Vector3f(1.0f, 0.0f, 0.5f));
  return c;
}

// A job that ran: metrics, a cloud, two frames, a checkpoint; ends in `final_state`.
Seeded seed(store::Store& s, State final_state) {
  Seeded out;
  const JobSpec spec =
      builtin_registry().validate({{"kind", "assets.sample"}, {"config", {{"num_points", 64}}}});
  out.id = s.create_job(spec, std::nullopt, "").id;
  EXPECT_TRUE(s.mark_running(out.id));
  const fs::path run = s.run_dir(out.id);
  store::JobWriter w(s, out.id);
  for (int step = 0; step < kSteps; ++step)
    for (const char* n : kNames) w.metric(step, n, step * 0.25 + (n[0] == 'l' ? 1 : 2));
  const PointCloud a = make_cloud(100, 0.f), b = make_cloud(50, 1.f);
  out.cloud_bytes = encode_clouds({&a, &b});
  write_file_atomic(run / "snapshots/pair.rcld", out.cloud_bytes);
  w.snapshot("cloud", "pair", 10, "application/x-reorient-cloud", "snapshots/pair.rcld",
             static_cast<std::int64_t>(out.cloud_bytes.size()));
  for (int i = 0; i < 2; ++i) {
    out.frame_bytes = std::string("\x89PNG\r\n\x1a\n", 8) + "frame" + std::to_string(i);
    const std::string rel = "snapshots/frame" + std::to_string(i) + ".png";
    write_file_atomic(run / rel, out.frame_bytes);
    w.snapshot("frame", "camera_front", 20 + i, "image/png", rel,
               static_cast<std::int64_t>(out.frame_bytes.size()));
  }
  out.checkpoint = (run / "artifacts/checkpoints/latest.pt").string();
  write_file_atomic(out.checkpoint, "weights");
  w.artifact("checkpoints/latest.pt", 7, out.checkpoint);
  store::Finish f;
  f.state = final_state;
  f.exit_status = final_state == State::kSucceeded ? 0 : 1;
  EXPECT_TRUE(w.finish(f));
  for (const auto& sn : s.snapshots(out.id, std::nullopt, 10)) {
    if (sn.kind == "cloud") out.cloud_sid = sn.id;
    if (sn.kind == "frame" && !out.frame_sid) out.frame_sid = sn.id;  // newest first
  }
  return out;
}

class ServedData : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(temp_dir("data"));
    {
      store::Store s(*dir_ / "data");
      done_ = new Seeded(seed(s, State::kSucceeded));
      failed_ = new Seeded(seed(s, State::kFailed));
    }
    server_ = new ServerProcess(*dir_ / "data");
  }
  static void TearDownTestSuite() {
    delete server_;
    delete done_;
    delete failed_;
    fs::remove_all(*dir_);
    delete dir_;
  }
  static std::string url(const Seeded& s, const std::string& rest) {
    return "/api/jobs/" + std::to_string(s.id) + rest;
  }
  static fs::path* dir_;
  static ServerProcess* server_;
  static Seeded *done_, *failed_;
};

fs::path* ServedData::dir_ = nullptr;
ServerProcess* ServedData::server_ = nullptr;
Seeded* ServedData::done_ = nullptr;
Seeded* ServedData::failed_ = nullptr;

TEST_F(ServedData, MetricsAsJsonWithFiltersAndPages) {
  auto c = server_->client();
  json all = get_json(c, url(*done_, "/metrics"));
  ASSERT_EQ(all["metrics"].size(), 3u * kSteps);
  EXPECT_TRUE(all["next_after_id"].is_null());
  EXPECT_EQ(all["metrics"][0]["name"], "loss");
  EXPECT_EQ(all["metrics"][4]["step"], 1);
  EXPECT_DOUBLE_EQ(all["metrics"][4]["value"].get<double>(), 1.25);

  const json lr = get_json(c, url(*done_, "/metrics?name=lr&since_step=1500"));
  ASSERT_EQ(lr["metrics"].size(), static_cast<std::size_t>(kSteps - 1501));
  EXPECT_EQ(lr["metrics"][0]["step"], 1501);
  for (const auto& m : lr["metrics"]) EXPECT_EQ(m["name"], "lr");
  const json slash = get_json(c, url(*done_, "/metrics?name=val%2Fangle_err&limit=5"));
  ASSERT_EQ(slash["metrics"].size(), 5u);
  EXPECT_EQ(slash["metrics"][0]["name"], "val/angle_err");

  // Pages of 2500 rows cover every row exactly once.
  std::set<std::int64_t> ids;
  std::string next = "0";
  int pages = 0;
  while (pages < 20) {
    const json page = get_json(c, url(*done_, "/metrics?limit=2500&after_id=" + next));
    ++pages;
    for (const auto& m : page["metrics"])
      EXPECT_TRUE(ids.insert(m["id"].get<std::int64_t>()).second);
    if (page["next_after_id"].is_null()) break;
    next = std::to_string(page["next_after_id"].get<std::int64_t>());
  }
  EXPECT_EQ(ids.size(), 3u * kSteps);
  EXPECT_EQ(pages, 3);

  const json job = get_json(c, url(*done_, ""));
  ASSERT_EQ(job["metrics"].size(), 3u);
  for (const auto& s : job["metrics"]) {
    EXPECT_EQ(s["count"], kSteps);
    EXPECT_EQ(s["last_step"], kSteps - 1);
  }
}

TEST_F(ServedData, MetricsAsCsv) {
  auto c = server_->client();
  auto r = c.Get(url(*done_, "/metrics?format=csv").c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/csv; charset=utf-8");
  std::istringstream in(r->body);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "step,name,value,wall_time");
  int rows = 0;
  while (std::getline(in, line)) {
    if (rows == 3 * 7 + 1) {
      EXPECT_EQ(line.substr(0, 10), "7,lr,2.75,");
    }
    ++rows;
  }
  EXPECT_EQ(rows, 3 * kSteps);
  r = c.Get(url(*done_, "/metrics?format=csv&limit=10").c_str());
  ASSERT_TRUE(r);
  EXPECT_FALSE(r->get_header_value("X-Next-After-Id").empty());
}

TEST_F(ServedData, CloudsAsBinaryAndPly) {
  auto c = server_->client();
  auto r = c.Get(url(*done_, "/clouds/" + std::to_string(done_->cloud_sid)).c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/x-reorient-cloud");
  EXPECT_EQ(r->body, done_->cloud_bytes);
  EXPECT_EQ(r->get_header_value("X-Snapshot-Step"), "10");
  EXPECT_EQ(decode_clouds(r->body).size(), 2u);
  auto latest = c.Get(url(*done_, "/clouds/latest?name=pair").c_str());
  ASSERT_TRUE(latest);
  EXPECT_EQ(latest->body, done_->cloud_bytes);

  auto ply =
      c.Get(url(*done_, "/clouds/" + std::to_string(done_->cloud_sid) + "?format=ply").c_str());
  ASSERT_TRUE(ply);
  ASSERT_EQ(ply->status, 200);
  EXPECT_EQ(ply->get_header_value("Content-Type"), "application/x-ply");
  write_file_atomic(*dir_ / "cloud.ply", ply->body);
  const PointCloud back = read_ply(*dir_ / "cloud.ply");
  ASSERT_EQ(back.size(), 150u);
  EXPECT_NEAR(back.xyz(100).x(), 1.0f, 1e-6);
  EXPECT_NEAR(back.rgb(0).z(), 0.5f, 1.0 / 255);

  auto not_cloud = c.Get(url(*done_, "/clouds/" + std::to_string(done_->frame_sid)).c_str());
  ASSERT_TRUE(not_cloud);
  EXPECT_EQ(not_cloud->status, 404);
}

TEST_F(ServedData, LatestFrameWithETagAndSnapshotList) {
  auto c = server_->client();
  auto r = c.Get(url(*done_, "/frames/latest").c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(r->body, done_->frame_bytes);
  const std::string etag = r->get_header_value("ETag");
  EXPECT_EQ(etag, "\"" + std::to_string(done_->frame_sid) + "\"");
  auto same = c.Get(url(*done_, "/frames/latest").c_str(), {{"If-None-Match", etag}});
  ASSERT_TRUE(same);
  EXPECT_EQ(same->status, 304);
  EXPECT_TRUE(same->body.empty());
  const json list = get_json(c, url(*done_, "/snapshots"));
  ASSERT_EQ(list["snapshots"].size(), 3u);
  EXPECT_EQ(list["snapshots"][0]["kind"], "frame");
  EXPECT_EQ(get_json(c, url(*done_, "/snapshots?kind=cloud"))["snapshots"].size(), 1u);
}

TEST_F(ServedData, EventsReplayEveryRowInOrder) {
  const auto events = read_events(server_->port(), url(*done_, "/events"), 100000, 30);
  std::size_t metrics = 0;
  for (std::size_t i = 1; i < events.size(); ++i)
    ASSERT_LT(std::stoll(events[i - 1].id), std::stoll(events[i].id));
  for (const auto& e : events) metrics += e.type == "metric";
  EXPECT_EQ(metrics, 3u * kSteps);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(json::parse(events.back().data)["state"], "succeeded");
}

// A snapshot's URL, in the list and in its event: a cloud by id, a frame as the latest of its
// name; the last field of the entry either way.
TEST_F(ServedData, SnapshotsCarryTheUrlOfTheirPayload) {
  auto c = server_->client();
  const json list = get_json(c, url(*done_, "/snapshots"))["snapshots"];
  ASSERT_EQ(list.size(), 3u);
  const auto expected_url = [&](const json& sn) {
    return sn["kind"] == "cloud" ? url(*done_, "/clouds/" + std::to_string(sn["sid"].get<int>()))
                                 : url(*done_, "/frames/latest?name=camera_front");
  };
  std::vector<std::string> keys;
  for (auto it = list[0].begin(); it != list[0].end(); ++it) keys.push_back(it.key());
  EXPECT_EQ(keys, (std::vector<std::string>{"sid", "kind", "name", "step", "mime", "size", "time",
                                            "url"}));
  for (const auto& sn : list) EXPECT_EQ(sn["url"], expected_url(sn)) << sn.dump();
  EXPECT_EQ(list.back()["url"], url(*done_, "/clouds/" + std::to_string(done_->cloud_sid)));
  const auto events =
      read_events(server_->port(), url(*done_, "/events?types=snapshot,state"), 100, 30);
  std::size_t snapshots = 0;
  for (const auto& e : events) {
    if (e.type != "snapshot") continue;
    ++snapshots;
    const json data = json::parse(e.data);
    EXPECT_EQ(data["url"], expected_url(data)) << e.data;
    json listed;
    for (const auto& sn : list)
      if (sn["sid"] == data["sid"]) listed = sn;
    ASSERT_FALSE(listed.is_null()) << e.data;
    EXPECT_EQ(data.dump(), listed.dump()) << "event and list agree";
  }
  EXPECT_EQ(snapshots, 3u);
}

TEST_F(ServedData, CheckpointIsRecordedAndResumeUsesIt) {
  auto c = server_->client();
  EXPECT_EQ(get_json(c, url(*done_, ""))["checkpoint"], done_->checkpoint);
  const json arts = get_json(c, url(*done_, "/artifacts"));
  bool found = false;
  for (const auto& a : arts["artifacts"])
    if (a["path"] == "checkpoints/latest.pt") found = a["announced"] == true;
  EXPECT_TRUE(found);
  auto r = c.Get(url(*done_, "/artifacts/checkpoints/latest.pt").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->body, "weights");

  r = c.Post(url(*failed_, "/resume").c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  EXPECT_EQ(json::parse(r->body)["resume_from"], failed_->checkpoint);
  ASSERT_TRUE(wait_state(c, failed_->id, "succeeded"));
  const json job = get_json(c, url(*failed_, ""));
  EXPECT_EQ(job["attempt"], 1);
  EXPECT_EQ(job["resume_from"], failed_->checkpoint);
  const std::string log = read_file(*dir_ / "data/runs" / std::to_string(failed_->id) / "log.txt");
  EXPECT_NE(log.find("resuming from " + failed_->checkpoint), std::string::npos) << log;
  // The second attempt appended to the same job: the first attempt's metrics are still there.
  EXPECT_EQ(get_json(c, url(*failed_, "/metrics?name=loss"))["metrics"].size(),
            static_cast<std::size_t>(kSteps));
}

}  // namespace
}  // namespace reorient::testing
