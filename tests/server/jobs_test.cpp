// End-to-end tests of the job API on a real server: submit, SSE (with a forced reconnect),
// results, idempotency, listing and deletion.
#include <netinet/in.h>
#include <sys/socket.h>

#include <set>
#include <thread>

#include "engine/geometry/ply.h"
#include "tests/server/server_fixture.h"

namespace reorient::testing {
namespace {

json sample_spec(const fs::path& mesh, int points) {
  return {{"kind", "assets.sample"},
          {"config", {{"mesh_path", mesh.string()}, {"num_points", points}, {"seed", 4}}}};
}

TEST(ServerJobs, SubmitFollowEventsAcrossAReconnectAndFetchResults) {
  const fs::path d = temp_dir("events");
  ServerProcess server(d / "data");
  auto c = server.client();
  MeshGate gate(d / "cube.obj");
  const auto id = submit(c, sample_spec(gate.path(), 3000));
  ASSERT_GT(id, 0);
  const std::string events_path = "/api/jobs/" + std::to_string(id) + "/events";

  // First connection: read until the job is running (it then waits for its mesh), drop it.
  auto first = read_events(server.port(), events_path, 2, 20);
  ASSERT_EQ(first.size(), 2u);
  EXPECT_EQ(first[0].type, "state");
  EXPECT_EQ(json::parse(first[0].data)["state"], "queued");
  EXPECT_EQ(json::parse(first[1].data)["state"], "running");

  ASSERT_TRUE(gate.feed());
  // Reconnect where we left off; the stream must end by itself once the job is over.
  auto rest =
      read_events(server.port(), events_path, 100000, 30, {{"Last-Event-ID", first.back().id}});
  ASSERT_FALSE(rest.empty());
  EXPECT_EQ(rest.back().type, "state");
  EXPECT_EQ(json::parse(rest.back().data)["state"], "succeeded");

  // The full replay equals the two halves: in order, nothing missing, nothing twice.
  auto all = read_events(server.port(), events_path, 100000, 30);
  ASSERT_EQ(all.size(), first.size() + rest.size());
  std::vector<client::SseEvent> joined = first;
  joined.insert(joined.end(), rest.begin(), rest.end());
  std::set<std::string> types;
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(all[i].id, joined[i].id);
    EXPECT_EQ(all[i].type, joined[i].type);
    EXPECT_EQ(all[i].data, joined[i].data);
    if (i) {
      EXPECT_LT(std::stoll(all[i - 1].id), std::stoll(all[i].id));
    }
    types.insert(all[i].type);
  }
  for (const char* t : {"state", "progress", "log", "artifact", "snapshot"})
    EXPECT_TRUE(types.count(t)) << "no " << t << " event";

  // ?last_event_id= resumes too, and ?types= filters.
  const auto mid = all[all.size() / 2].id;
  auto tail = read_events(server.port(), events_path + "?last_event_id=" + mid, 100000, 30);
  ASSERT_FALSE(tail.empty());
  EXPECT_EQ(std::stoll(tail.front().id), std::stoll(all[all.size() / 2 + 1].id));
  auto states = read_events(server.port(), events_path + "?types=state", 100000, 30);
  ASSERT_EQ(states.size(), 3u);  // queued, running, succeeded
  for (const auto& e : states) EXPECT_EQ(e.type, "state");

  // The job's record, its run directory and its artifacts.
  const json job = get_json(c, "/api/jobs/" + std::to_string(id));
  EXPECT_EQ(job["state"], "succeeded");
  EXPECT_EQ(job["exit_status"], 0);
  EXPECT_DOUBLE_EQ(job["progress"]["fraction"].get<double>(), 1.0);
  EXPECT_EQ(job["summary"]["num_points"], 3000);
  EXPECT_EQ(job["spec"]["config"]["num_points"], 3000);
  const fs::path run = d / "data/runs" / std::to_string(id);
  for (const char* f : {"spec.json", "metrics.csv", "summary.json", "log.txt"})
    EXPECT_TRUE(fs::exists(run / f)) << f;
  EXPECT_EQ(json::parse(read_file(run / "summary.json"))["status"], "succeeded");

  const json arts = get_json(c, "/api/jobs/" + std::to_string(id) + "/artifacts");
  std::set<std::string> names;
  for (const auto& a : arts["artifacts"]) names.insert(a["path"].get<std::string>());
  EXPECT_TRUE(names.count("cloud.ply"));
  EXPECT_TRUE(names.count("preview.png"));
  auto ply = c.Get(("/api/jobs/" + std::to_string(id) + "/artifacts/cloud.ply").c_str());
  ASSERT_TRUE(ply);
  ASSERT_EQ(ply->status, 200);
  EXPECT_EQ(ply->get_header_value("Content-Type"), "application/x-ply");
  write_file_atomic(d / "fetched.ply", ply->body);
  EXPECT_EQ(read_ply(d / "fetched.ply").size(), 3000u);
  auto frame = c.Get(("/api/jobs/" + std::to_string(id) + "/frames/latest").c_str());
  ASSERT_TRUE(frame);
  ASSERT_EQ(frame->status, 200);
  EXPECT_EQ(frame->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(frame->body.substr(1, 3), "PNG");
  auto log = c.Get(("/api/jobs/" + std::to_string(id) + "/log").c_str());
  ASSERT_TRUE(log);
  EXPECT_NE(log->body.find("faces"), std::string::npos) << log->body;
  fs::remove_all(d);
}

TEST(ServerJobs, IdleEventStreamsGetHeartbeats) {
  const fs::path d = temp_dir("heartbeat");
  ServerProcess server(d / "data", {"--heartbeat", "0.3"});
  auto c = server.client();
  MeshGate gate(d / "cube.obj");
  const auto id = submit(c, sample_spec(gate.path(), 100));
  ASSERT_TRUE(wait_state(c, id, "running"));
  httplib::Client raw("127.0.0.1", server.port());
  std::string text;
  const auto end = Clock::now() + std::chrono::milliseconds(1500);
  raw.Get(("/api/jobs/" + std::to_string(id) + "/events").c_str(),
          [&](const char* data, std::size_t n) {
            text.append(data, n);
            return Clock::now() < end;
          });
  std::size_t beats = 0;
  for (auto p = text.find(": keep-alive\n\n"); p != std::string::npos;
       p = text.find(": keep-alive\n\n", p + 1))
    ++beats;
  EXPECT_GE(beats, 2u) << text;
  EXPECT_EQ(text.rfind("retry: ", 0), 0u) << text;
  ASSERT_TRUE(gate.feed());
  ASSERT_TRUE(wait_state(c, id, "succeeded"));
  fs::remove_all(d);
}

TEST(ServerJobs, IdempotencyKeyReturnsTheSameJobOrRefusesAnotherBody) {
  const fs::path d = temp_dir("idem");
  ServerProcess server(d / "data");
  auto c = server.client();
  const std::string body = R"({"kind":"assets.sample","config":{"num_points":300,"seed":1}})";
  const std::string same =
      R"({ "config": {"seed": 1, "num_points": 300}, "kind": "assets.sample" })";
  auto a = c.Post("/api/jobs", {{"Idempotency-Key", "k-1"}}, body, "application/json");
  ASSERT_TRUE(a);
  ASSERT_EQ(a->status, 201) << a->body;
  const auto id = json::parse(a->body)["id"];
  auto b = c.Post("/api/jobs", {{"Idempotency-Key", "k-1"}}, same, "application/json");
  ASSERT_TRUE(b);
  EXPECT_EQ(b->status, 200) << b->body;
  EXPECT_EQ(json::parse(b->body)["id"], id);
  auto other =
      c.Post("/api/jobs", {{"Idempotency-Key", "k-1"}},
             R"({"kind":"assets.sample","config":{"num_points":301}})", "application/json");
  ASSERT_TRUE(other);
  EXPECT_EQ(other->status, 422);
  EXPECT_EQ(other->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_EQ(json::parse(other->body)["field"], "Idempotency-Key");
  auto fresh = c.Post("/api/jobs", {{"Idempotency-Key", "k-2"}}, body, "application/json");
  ASSERT_TRUE(fresh);
  EXPECT_EQ(fresh->status, 201);
  EXPECT_NE(json::parse(fresh->body)["id"], id);
  const json list = get_json(c, "/api/jobs");
  EXPECT_EQ(list["total"], 2);
  fs::remove_all(d);
}

TEST(ServerJobs, ListFiltersPagesAndDeletesOnlyFinishedJobs) {
  const fs::path d = temp_dir("list");
  ServerProcess server(d / "data", {"--max-jobs", "2"});
  auto c = server.client();
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 3; ++i)
    ids.push_back(submit(c, {{"kind", "assets.sample"}, {"config", {{"num_points", 200 + i}}}}));
  for (auto id : ids) ASSERT_TRUE(wait_state(c, id, "succeeded")) << id;
  MeshGate gate(d / "cube.obj");
  const auto waiting = submit(c, sample_spec(gate.path(), 100));
  ASSERT_TRUE(wait_state(c, waiting, "running"));

  json page = get_json(c, "/api/jobs?limit=2");
  EXPECT_EQ(page["total"], 4);
  ASSERT_EQ(page["jobs"].size(), 2u);
  EXPECT_EQ(page["jobs"][0]["id"], waiting);  // newest first
  page = get_json(c, "/api/jobs?limit=2&offset=2");
  ASSERT_EQ(page["jobs"].size(), 2u);
  EXPECT_EQ(page["jobs"][1]["id"], ids[0]);
  page = get_json(c, "/api/jobs?state=succeeded");
  EXPECT_EQ(page["total"], 3);
  page = get_json(c, "/api/jobs?state=running&kind=assets.sample");
  EXPECT_EQ(page["total"], 1);
  page = get_json(c, "/api/jobs?kind=encoder.nothing");
  EXPECT_EQ(page["total"], 0);

  const std::string running_url = "/api/jobs/" + std::to_string(waiting);
  auto del = c.Delete(running_url.c_str());
  ASSERT_TRUE(del);
  EXPECT_EQ(del->status, 409);
  EXPECT_EQ(del->get_header_value("Content-Type"), "application/problem+json");
  ASSERT_TRUE(gate.feed());
  ASSERT_TRUE(wait_state(c, waiting, "succeeded"));
  del = c.Delete(running_url.c_str());
  ASSERT_TRUE(del);
  EXPECT_EQ(del->status, 200) << del->body;
  auto gone = c.Get(running_url.c_str());
  ASSERT_TRUE(gone);
  EXPECT_EQ(gone->status, 404);
  EXPECT_FALSE(fs::exists(d / "data/runs" / std::to_string(waiting)));
  EXPECT_EQ(get_json(c, "/api/jobs")["total"], 3);
  fs::remove_all(d);
}

TEST(ServerJobs, AFailingJobKeepsItsErrorExitStatusAndLogTail) {
  const fs::path d = temp_dir("fail");
  ServerProcess server(d / "data");
  auto c = server.client();
  MeshGate gate(d / "broken.obj");
  const auto id = submit(c, sample_spec(gate.path(), 100));
  ASSERT_TRUE(wait_state(c, id, "running"));
  ASSERT_TRUE(gate.feed("v 0 0 0\nf 1 2 3\n"));  // a face naming missing vertices
  ASSERT_TRUE(wait_state(c, id, "failed"));
  const json job = get_json(c, "/api/jobs/" + std::to_string(id));
  EXPECT_EQ(job["exit_status"], 1);
  ASSERT_TRUE(job["error"].is_string());
  ASSERT_TRUE(job["log_tail"].is_string());
  EXPECT_NE(job["log_tail"].get<std::string>().find("job failed"), std::string::npos)
      << job["log_tail"];
  EXPECT_EQ(json::parse(read_file(d / "data/runs" / std::to_string(id) / "summary.json"))["status"],
            "failed");
  fs::remove_all(d);
}

}  // namespace
}  // namespace reorient::testing

namespace reorient::testing {
namespace {

// An interactive session (sim.interactive) through the server: the submission's answer carries
// the control token, only its holder steers the session, bad controls are refused naming the
// member, the job applies a control and shows it, and ended or control-less jobs refuse them.
TEST(ServerControls, OnlyTheTokenHolderSteersALiveSessionAndEndedJobsRefuse) {
  const fs::path d = temp_dir("controls");
  ServerProcess server(d / "data", {"--allow-path", REORIENT_SOURCE_DIR});
  auto c = std::make_unique<httplib::Client>(server.client());  // replaced after a restart
  const json session = {
      {"kind", "sim.interactive"},
      {"config",
       {{"checkpoint", std::string(REORIENT_SOURCE_DIR) + "/models/policy_teacher_small/policy_best.pt"},
        {"task",
         {{"object_reset_rotation", "identity"},
          {"goal_sampling", "relative"},
          {"goal_axis", "z"},
          {"goal_angle", {0.2, 0.4}}}},
        {"cloud_rate", 0},
        {"frame_rate", 10},
        {"viewer", {{"width", 96}, {"height", 72}}},
        {"max_duration_s", 120}}}};
  const httplib::Headers idem = {{"Idempotency-Key", "session-1"}};
  auto r = c->Post("/api/jobs", idem, session.dump(), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const json answer = json::parse(r->body);
  ASSERT_TRUE(answer.contains("control_token")) << r->body;
  const std::string token = answer["control_token"];
  EXPECT_EQ(token.size(), 32u);
  const std::int64_t id = answer["id"];
  const std::string base = "/api/jobs/" + std::to_string(id);
  // A replay of the submission gets the same token; the job record never shows it.
  r = c->Post("/api/jobs", idem, session.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body).value("control_token", ""), token);
  EXPECT_FALSE(get_json(*c, base).contains("control_token"));
  ASSERT_TRUE(wait_state(*c, id, "running", 60));

  auto send = [&](const std::string& body, const std::string& tok) {
    httplib::Headers h;
    if (!tok.empty()) h.emplace("X-Control-Token", tok);
    return c->Post((base + "/controls").c_str(), h, body, "application/json");
  };
  const std::string goal =
      R"({"action": "set_goal", "axis": [0, 0, 2], "angle": 0.3, "relative": true})";
  r = send(goal, "");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401) << r->body;
  r = send(goal, std::string(32, '0'));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403) << r->body;
  EXPECT_NE(r->body.find("control token"), std::string::npos) << r->body;
  r = send("{not json", token);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400) << r->body;
  r = send(R"({"action": "set_goal", "quaternion": [0, 0, 0, 0]})", token);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_EQ(json::parse(r->body).value("field", ""), "quaternion") << r->body;

  r = send(goal, token);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  const json sent = json::parse(r->body);
  EXPECT_EQ(sent["job_id"], id);
  EXPECT_EQ(sent["control"]["axis"], json({0.0, 0.0, 1.0})) << "normalised";
  const std::int64_t cid = sent["control_id"];
  // The job applies it: a control_applied metric carries its id, and the log says what it did.
  auto applied = [&](std::int64_t control_id) {
    return wait_until(
        [&] {
          const json m = get_json(*c, base + "/metrics?name=control_applied");
          if (!m.is_object()) return false;
          for (const auto& row : m["metrics"])
            if (row["value"].get<double>() == double(control_id)) return true;
          return false;
        },
        30);
  };
  EXPECT_TRUE(applied(cid));
  EXPECT_TRUE(wait_until(
      [&] {
        auto lr = c->Get((base + "/log").c_str());
        return lr && lr->body.find("goal set") != std::string::npos;
      },
      10));
  // Live frames under the name "live" (when this machine has EGL).
  auto fr = c->Get((base + "/frames/latest?name=live").c_str());
  ASSERT_TRUE(fr);
  if (fr->status == 200) {
    EXPECT_EQ(fr->get_header_value("Content-Type"), "image/jpeg");
    EXPECT_FALSE(fr->get_header_value("X-Snapshot-Step").empty());
  }

  // A viewer that stops reading: its event stream fills its socket and stays stalled while the
  // session goes on stepping and publishing, and the server's memory stays bounded (the events
  // wait in the store, not in the server).
  {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    const int small = 4096;
    ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(server.port()));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    const std::string req = "GET " + base + "/events HTTP/1.1\r\nHost: 127.0.0.1:" +
                            std::to_string(server.port()) + "\r\n\r\n";
    ASSERT_EQ(::send(fd, req.data(), req.size(), MSG_NOSIGNAL), static_cast<ssize_t>(req.size()));
    auto rss_kb = [&] {
      const std::string st = read_file("/proc/" + std::to_string(server.pid()) + "/status");
      const auto p = st.find("VmRSS:");
      return p == std::string::npos ? 0L : std::stol(st.substr(p + 6));
    };
    auto last_tick = [&] {
      const json j = get_json(*c, base);
      for (const auto& m : j["metrics"])
        if (m["name"] == "rot_dist") return m["last_step"].get<long>();
      return -1L;
    };
    const long rss0 = rss_kb(), tick0 = last_tick();
    std::this_thread::sleep_for(std::chrono::seconds(4));  // ~40 frames, ~300 metric rows
    const long rss1 = rss_kb(), tick1 = last_tick();
    EXPECT_GT(tick1, tick0) << "the session kept stepping beside the stalled viewer";
    EXPECT_LT(rss1 - rss0, 16 * 1024) << "server RSS grew from " << rss0 << " to " << rss1 << " kB";
    auto fr2 = c->Get((base + "/frames/latest?name=live").c_str());
    ASSERT_TRUE(fr2) << "the server still answers";
    ::close(fd);
  }

  // The server killed and started again: the session goes on and still takes controls (they
  // travel through the store).
  server.kill9();
  server.start();
  c = std::make_unique<httplib::Client>(server.client());
  ASSERT_EQ(job_state(*c, id), "running");
  r = send(R"({"action": "speed", "factor": 2})", token);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  EXPECT_TRUE(applied(json::parse(r->body)["control_id"].get<std::int64_t>()));

  // An ended session refuses them.
  r = c->Post((base + "/cancel").c_str(), "", "application/json");
  ASSERT_TRUE(r);
  ASSERT_TRUE(wait_state(*c, id, "cancelled", 60));
  r = send(R"({"action": "pause"})", token);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 409) << r->body;
  EXPECT_NE(r->body.find("already ended"), std::string::npos) << r->body;
  // A job of a kind without controls refuses them, whatever its state (the server runs
  // one job at a time: after the session).
  write_file_atomic(d / "cube.obj", cube_obj());
  const auto other = submit(*c, {{"kind", "assets.sample"},
                                {"config", {{"mesh_path", (d / "cube.obj").string()}, {"num_points", 64}}}});
  ASSERT_TRUE(wait_state(*c, other, "succeeded", 60));
  r = c->Post(("/api/jobs/" + std::to_string(other) + "/controls").c_str(),
             {{"X-Control-Token", token}}, R"({"action": "pause"})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 409) << r->body;
  EXPECT_NE(r->body.find("takes no controls"), std::string::npos) << r->body;

}

}  // namespace
}  // namespace reorient::testing
