// Hostile input: every bad request gets a 4xx problem+json answer and the server keeps serving.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include "tests/server/server_fixture.h"

namespace reorient::testing {
namespace {

struct RawReply {
  int status = 0;
  std::string headers, body;
};

// Sends bytes on a fresh connection and reads the answer until the server closes (bounded).
RawReply raw(int port, const std::string& request) {
  RawReply out;
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  timeval tv{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return out;
  }
  std::size_t sent = 0;
  while (sent < request.size()) {
    const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<std::size_t>(n);
  }
  std::string data;
  char buf[8192];
  while (true) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    data.append(buf, static_cast<std::size_t>(n));
    const auto hdr_end = data.find("\r\n\r\n");
    if (hdr_end != std::string::npos) {
      const auto cl = data.find("Content-Length: ");
      if (cl != std::string::npos && cl < hdr_end) {
        const std::size_t len = std::stoul(data.substr(cl + 16));
        if (data.size() >= hdr_end + 4 + len) break;
      }
    }
  }
  ::close(fd);
  if (data.rfind("HTTP/1.1 ", 0) == 0) out.status = std::stoi(data.substr(9, 3));
  const auto hdr_end = data.find("\r\n\r\n");
  out.headers = data.substr(0, hdr_end);
  if (hdr_end != std::string::npos) out.body = data.substr(hdr_end + 4);
  return out;
}

std::string host(int port) { return "Host: 127.0.0.1:" + std::to_string(port) + "\r\n"; }

class Hostile : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(temp_dir("hostile"));
    server_ = new ServerProcess(*dir_ / "data");
    auto c = server_->client();
    job_ = submit(c, {{"kind", "assets.sample"}, {"config", {{"num_points", 100}}}});
    ASSERT_TRUE(wait_state(c, job_, "succeeded"));
    // A link inside artifacts/ that leads out of the run directory.
    fs::create_symlink(*dir_ / "data/reorient.db",
                       *dir_ / "data/runs" / std::to_string(job_) / "artifacts/escape.db");
  }
  static void TearDownTestSuite() {
    delete server_;
    fs::remove_all(*dir_);
    delete dir_;
  }

  // The answer must be a 4xx problem document whose status matches the response.
  static void expect_problem(int status, const std::string& content_type, const std::string& body,
                             int want, const std::string& what) {
    SCOPED_TRACE(what);
    EXPECT_EQ(status, want) << body;
    EXPECT_GE(status, 400);
    EXPECT_LT(status, 500);
    EXPECT_EQ(content_type, "application/problem+json");
    const json p = json::parse(body, nullptr, false);
    ASSERT_TRUE(p.is_object()) << body;
    EXPECT_EQ(p["status"], status);
    EXPECT_TRUE(p["title"].is_string());
    EXPECT_TRUE(p["detail"].is_string());
    EXPECT_TRUE(p["type"].is_string());
  }
  void expect(const httplib::Result& r, int want, const std::string& what) {
    ASSERT_TRUE(r) << what << ": no response";
    expect_problem(r->status, r->get_header_value("Content-Type"), r->body, want, what);
    ++checked_;
  }
  void expect_raw(const std::string& request, int want, const std::string& what) {
    const RawReply r = raw(server_->port(), request);
    std::string ct;
    const auto pos = r.headers.find("Content-Type: ");
    if (pos != std::string::npos)
      ct = r.headers.substr(pos + 14, r.headers.find("\r\n", pos) - pos - 14);
    expect_problem(r.status, ct, r.body, want, what);
    EXPECT_NE(r.headers.find("Content-Length: "), std::string::npos) << what << ": " << r.headers;
    ++checked_;
  }
  std::string job_path(const std::string& rest = "") const {
    return "/api/jobs/" + std::to_string(job_) + rest;
  }

  static fs::path* dir_;
  static ServerProcess* server_;
  static std::int64_t job_;
  int checked_ = 0;
};

fs::path* Hostile::dir_ = nullptr;
ServerProcess* Hostile::server_ = nullptr;
std::int64_t Hostile::job_ = 0;

TEST_F(Hostile, EveryBadRequestIsAClear4xxProblemAndTheServerStaysUp) {
  auto c = server_->client();
  auto post = [&](const std::string& body, const char* type = "application/json") {
    return c.Post("/api/jobs", body, type);
  };
  expect(post("{\"kind\": "), 400, "truncated JSON");
  expect(post("   "), 400, "empty body");
  expect(post("{\"kind\": \"assets.sample\",}"), 400, "trailing comma");
  expect(post("{\"kind\": \"\xff\xfe\"}"), 400, "invalid UTF-8");
  expect(post("[1, 2, 3]"), 422, "spec is not an object");
  expect(post(R"({"kind": 5})"), 422, "kind of the wrong type");
  expect(post(R"({"kind": "nope.nothing"})"), 422, "unknown kind");
  expect(post(R"({"config": {}})"), 422, "missing kind");
  expect(post(R"({"kind":"assets.sample","config":{"num_points":"many"}})"), 422, "wrong type");
  expect(post(R"({"kind":"assets.sample","config":{"num_points":-1}})"), 422, "out of range");
  expect(post(R"({"kind":"assets.sample","config":{"num_points":1e300}})"), 422, "huge int");
  expect(post(R"({"kind":"assets.sample","config":{"colour":"red"}})"), 422, "unknown key");
  expect(post(R"({"kind":"assets.sample","extra":1})"), 422, "unknown top-level key");
  expect(post(R"({"kind":"assets.sample","config":[]})"), 422, "config not an object");
  expect(post(std::string(10000, '[') + std::string(10000, ']')), 400, "10000 nested arrays");
  {
    std::string wide = "{";
    for (int i = 0; i < 5000; ++i) wide += (i ? ",\"k" : "\"k") + std::to_string(i) + "\":0";
    expect(post(wide + "}"), 400, "object with 5000 keys");
  }
  expect(post(std::string(2 << 20, ' ')), 413, "2 MiB body");
  expect(post(R"({"kind":"assets.sample"})", "text/plain"), 415, "wrong content type");
  expect(post("kind=assets.sample", "application/x-www-form-urlencoded"), 415, "form body");
  expect(c.Post("/api/jobs", {{"Idempotency-Key", std::string(300, 'k')}},
                R"({"kind":"assets.sample"})", "application/json"),
         400, "Idempotency-Key too long");

  // The field path of a validation error.
  auto r = post(R"({"kind":"assets.sample","config":{"num_points":"many"}})");
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body)["field"], "config.num_points");
  // Every problem of a spec at once, each with its field.
  r = post(R"({"kind":"assets.sample","config":{"num_points":-1,"seed":"x","colour":1}})");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422);
  const json many = json::parse(r->body);
  std::vector<std::string> fields;
  for (const auto& e : many["errors"]) fields.push_back(e["field"]);
  EXPECT_EQ(fields, (std::vector<std::string>{"config.seed", "config.num_points", "config.colour"}))
      << r->body;
  EXPECT_EQ(many["field"], "config.seed");  // the first, in the config's field order

  // Ids, routes and methods.
  expect(c.Get("/api/jobs/abc"), 400, "non-numeric id");
  expect(c.Get("/api/jobs/0"), 400, "id zero");
  expect(c.Get("/api/jobs/-3"), 400, "negative id");
  expect(c.Get("/api/jobs/123456789012345678901234"), 400, "id too long");
  expect(c.Get("/api/jobs/987654"), 404, "unknown id");
  expect(c.Get("/api/jobs/987654/metrics"), 404, "metrics of an unknown id");
  expect(c.Get("/api/nope"), 404, "unknown route");
  expect(c.Get("/api/jobs/1/nope"), 404, "unknown sub-resource");
  expect(c.Put("/api/jobs", "{}", "application/json"), 405, "PUT on the collection");
  expect(c.Delete("/api/health"), 405, "DELETE on health");
  expect(c.Patch(job_path().c_str(), "{}", "application/json"), 405, "PATCH on a job");
  expect(c.Get(job_path("/cancel").c_str()), 405, "GET on cancel");
  auto m405 = c.Put("/api/jobs", "{}", "application/json");
  ASSERT_TRUE(m405);
  EXPECT_NE(m405->get_header_value("Allow").find("POST"), std::string::npos);
  expect(c.Post(job_path("/cancel").c_str()), 409, "cancel a finished job");
  expect(c.Post(job_path("/resume").c_str()), 409, "resume a succeeded job");

  // Query parameters.
  expect(c.Get("/api/jobs?limit=5000"), 400, "page too large");
  expect(c.Get("/api/jobs?limit=abc"), 400, "limit not a number");
  expect(c.Get("/api/jobs?limit=0"), 400, "limit zero");
  expect(c.Get("/api/jobs?offset=-1"), 400, "negative offset");
  expect(c.Get("/api/jobs?state=bogus"), 400, "unknown state");
  expect(c.Get("/api/jobs?frobnicate=1"), 400, "unknown parameter");
  expect(c.Get(job_path("/metrics?format=xml").c_str()), 400, "metrics format");
  expect(c.Get(job_path("/metrics?since_step=1e5").c_str()), 400, "since_step not an integer");
  expect(c.Get(job_path("/metrics?limit=100000000").c_str()), 400, "metrics limit");
  expect(c.Get(job_path("/events?types=bogus").c_str()), 400, "unknown event type");
  expect(c.Get(job_path("/events").c_str(), {{"Last-Event-ID", "abc"}}), 400, "bad Last-Event-ID");
  expect(c.Get(job_path("/log?tail=0").c_str()), 400, "log tail zero");
  expect(c.Get(job_path("/clouds/abc").c_str()), 400, "cloud id not a number");
  expect(c.Get(job_path("/clouds/999").c_str()), 404, "unknown cloud");
  expect(c.Get(job_path("/clouds/latest?format=obj").c_str()), 400, "cloud format");
  expect(c.Get(job_path("/frames/latest?name=nothing").c_str()), 404, "unknown frame name");
  expect(c.Get(job_path("/snapshots?kind=video").c_str()), 400, "snapshot kind");

  // Artifact paths that try to leave the run directory.
  const std::string h = host(server_->port());
  const std::string close = "Connection: close\r\n\r\n";
  expect_raw("GET " + job_path("/artifacts/../../../reorient.db") + " HTTP/1.1\r\n" + h + close,
             400, "dot-dot traversal");
  expect_raw("GET " + job_path("/artifacts/%2e%2e/%2e%2e/spec.json") + " HTTP/1.1\r\n" + h + close,
             400, "encoded traversal");
  expect_raw("GET " + job_path("/artifacts//etc/passwd") + " HTTP/1.1\r\n" + h + close, 400,
             "absolute path");
  expect_raw("GET " + job_path("/artifacts/a%00b") + " HTTP/1.1\r\n" + h + close, 400,
             "NUL in the path");
  expect(c.Get(job_path("/artifacts/escape.db").c_str()), 400, "symlink leading outside");
  expect(c.Get(job_path("/artifacts/missing.ply").c_str()), 404, "missing artifact");
  std::string deep;
  for (int i = 0; i < 3000; ++i) deep += "a/";
  expect(c.Get(job_path("/artifacts/" + deep + "x").c_str()), 400, "path longer than PATH_MAX");
  expect(c.Get(job_path("/artifacts/cloud.ply").c_str(), {{"Range", "bytes=0-1,2-3,0-9"}}), 416,
         "overlapping ranges");

  // A POST without Content-Length has no body (not "read until the timeout").
  const auto t0 = Clock::now();
  expect_raw("POST " + job_path("/cancel") + " HTTP/1.1\r\n" + h + close, 409,
             "POST without Content-Length");
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 2.0);

  // Protocol-level garbage and the DNS-rebinding guards.
  expect_raw("HELLO\r\n\r\n", 400, "garbage request line");
  expect_raw("GET /" + std::string(20000, 'a') + " HTTP/1.1\r\n" + h + close, 414, "URI too long");
  expect_raw("GET /api/jobs HTTP/1.0\r\n\r\n", 400, "no Host header");
  expect_raw("GET /api/jobs HTTP/1.1\r\nHost: evil.example:" + std::to_string(server_->port()) +
                 "\r\n" + close,
             403, "foreign Host");
  expect_raw("GET /api/jobs HTTP/1.1\r\nHost: 127.0.0.1:1\r\n" + close, 403, "wrong port in Host");
  expect(c.Post("/api/jobs", {{"Origin", "http://evil.example"}}, R"({"kind":"assets.sample"})",
                "application/json"),
         403, "foreign Origin");
  expect(
      c.Post("/api/jobs", {{"Origin", "null"}}, R"({"kind":"assets.sample"})", "application/json"),
      403, "null Origin");
  expect(c.Post(job_path("/cancel").c_str(),
                {{"Origin", "http://127.0.0.1:" + std::to_string(server_->port() + 1)}}, "",
                "application/json"),
         403, "Origin with another port");

  EXPECT_GE(checked_, 30);
  auto ok = c.Post("/api/jobs", {{"Origin", "http://127.0.0.1:" + std::to_string(server_->port())}},
                   R"({"kind":"assets.sample","config":{"num_points":50}})", "application/json");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 201) << "a same-origin request is fine";
  auto health = c.Get("/api/health");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  EXPECT_EQ(json::parse(health->body)["status"], "ok");
}

// Where a path field sits in a kind's schema: object keys, "[]" for an element of an array.
void path_slots(const json& s, std::vector<std::string> at,
                std::vector<std::vector<std::string>>* out) {
  const std::string type = s.value("type", "");
  if (type == "object") {
    for (const auto& [k, sub] : s["properties"].items()) {
      auto next = at;
      next.push_back(k);
      path_slots(sub, next, out);
    }
  } else if (type == "array") {
    at.push_back("[]");
    path_slots(s["items"], at, out);
  } else if (type == "string" && s.value("format", "") == "path") {
    out->push_back(at);
  }
}

// Sets the slot to `value` in `config` (an array slot becomes a one-element array) and returns
// its field path as errors name it.
std::string set_slot(json* config, const std::vector<std::string>& slot, const std::string& value) {
  std::string field = "config";
  json* at = config;
  for (std::size_t i = 0; i < slot.size(); ++i) {
    if (slot[i] == "[]") {
      EXPECT_EQ(i + 1, slot.size()) << "only arrays of paths are filled by this test";
      *at = json::array({value});
      return field + "[0]";
    }
    field += "." + slot[i];
    if (!at->is_object()) *at = json::object();
    at = &(*at)[slot[i]];
  }
  *at = value;
  return field;
}

TEST_F(Hostile, JobsMayNameOnlyFilesInsideTheAllowedFolders) {
  auto c = server_->client();
  const fs::path inside = *dir_ / "models_of_the_test";
  fs::create_directories(inside);
  fs::create_symlink("/etc", *dir_ / "etc_link");
  const std::vector<std::pair<std::string, std::string>> outside = {
      {"/etc/passwd", "an absolute path"},
      {(*dir_ / "../../etc/passwd").string(), "dot-dot out of an allowed folder"},
      {(*dir_ / "etc_link/passwd").string(), "a symlink out of an allowed folder"},
      {"../../../../../../../../etc/passwd", "a relative path"},
  };
  auto r = c.Get("/api/kinds");
  ASSERT_TRUE(r && r->status == 200);
  int fields = 0;
  for (const auto& k : json::parse(r->body)) {
    std::vector<std::vector<std::string>> slots;
    path_slots(k["schema"], {}, &slots);
    // Every path field at an allowed file first, so only the one under test is refused.
    json base = k["defaults"];
    for (const auto& slot : slots) set_slot(&base, slot, (inside / "file.bin").string());
    for (const auto& slot : slots) {
      for (const auto& [bad, what] : outside) {
        json config = base;
        const std::string field = set_slot(&config, slot, bad);
        const json spec = {{"kind", k["kind"]}, {"config", config}};
        auto res = c.Post("/api/jobs", spec.dump(), "application/json");
        const std::string label = k["kind"].get<std::string>() + " " + field + ": " + what;
        expect(res, 403, label);
        if (!res) continue;
        const json p = json::parse(res->body, nullptr, false);
        EXPECT_EQ(p.value("field", ""), field) << label;
        EXPECT_NE(p.value("detail", "").find("--allow-path"), std::string::npos) << res->body;
      }
      ++fields;
    }
  }
  EXPECT_GE(fields, 10);  // the kinds' file fields (tests/jobs/registry_test.cpp lists them)
  // Inside: a mesh in the test's folder is accepted (and the job runs).
  write_file_atomic(inside / "cube.obj", cube_obj());
  const auto id = submit(c, {{"kind", "assets.sample"},
                             {"config", {{"mesh_path", (inside / "cube.obj").string()},
                                         {"num_points", 50}}}});
  EXPECT_TRUE(wait_state(c, id, "succeeded"));
  EXPECT_EQ(get_json(c, "/api/health")["status"], "ok");
}

TEST(ServerAuth, TokenGuardsEveryRequestButHealthAndThePage) {
  const fs::path d = temp_dir("token");
  ServerProcess server(d / "data", {"--token", "s3cret"});
  auto c = server.client();
  const httplib::Headers good = {{"Authorization", "Bearer s3cret"}};
  auto r = c.Get("/api/jobs");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_NE(r->get_header_value("WWW-Authenticate").find("Bearer"), std::string::npos);
  r = c.Get("/api/jobs", {{"Authorization", "Bearer wrong"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403);
  r = c.Get("/api/jobs", {{"Authorization", "Basic czNjcmV0"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  r = c.Post("/api/jobs", R"({"kind":"assets.sample"})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  r = c.Get("/api/nope");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401) << "unknown API routes reveal nothing without the token";
  r = c.Get("/api/health");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  r = c.Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  r = c.Get("/api/jobs", good);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  r = c.Get("/api/jobs?access_token=s3cret");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << "EventSource-style query token on a GET";
  r = c.Post("/api/jobs?access_token=s3cret", R"({"kind":"assets.sample"})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401) << "a query token never authorises a mutating request";
  r = c.Post("/api/jobs", good, R"({"kind":"assets.sample","config":{"num_points":50}})",
             "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 201);
  fs::remove_all(d);
}

TEST(ServerAuth, PublicReadOpensReadsOnly) {
  const fs::path d = temp_dir("public_read");
  ServerProcess server(d / "data", {"--token", "s3cret", "--public-read"});
  auto c = server.client();
  auto r = c.Get("/api/jobs");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  r = c.Get("/api/kinds");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  r = c.Post("/api/jobs", R"({"kind":"assets.sample"})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  r = c.Delete("/api/jobs/1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  fs::remove_all(d);
}

TEST(ServerStreams, StreamsBeyondTheLimitGet503WhileRestKeepsWorking) {
  const fs::path d = temp_dir("streams");
  ServerProcess server(d / "data", {"--max-streams", "2"});
  auto c = server.client();
  MeshGate gate(d / "cube.obj");
  const auto id =
      submit(c, {{"kind", "assets.sample"},
                 {"config", {{"mesh_path", gate.path().string()}, {"num_points", 100}}}});
  ASSERT_TRUE(wait_state(c, id, "running"));
  const std::string path = "/api/jobs/" + std::to_string(id) + "/events";
  std::vector<std::thread> open;
  std::atomic<int> received{0};
  for (int i = 0; i < 2; ++i)
    open.emplace_back(
        [&] { received += static_cast<int>(read_events(server.port(), path, 1000, 20).size()); });
  ASSERT_TRUE(wait_until([&] { return get_json(c, "/api/health")["streams"]["active"] == 2; }, 10));
  auto r = c.Get(path.c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503);
  EXPECT_EQ(r->get_header_value("Retry-After"), "5");
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
  for (int i = 0; i < 50; ++i) {
    auto h = c.Get("/api/jobs");
    ASSERT_TRUE(h);
    ASSERT_EQ(h->status, 200);
  }
  ASSERT_TRUE(gate.feed());
  for (auto& t : open) t.join();  // both streams end with the job
  EXPECT_GT(received.load(), 4);
  EXPECT_TRUE(wait_until([&] { return get_json(c, "/api/health")["streams"]["active"] == 0; }, 10));
  fs::remove_all(d);
}

}  // namespace
}  // namespace reorient::testing
