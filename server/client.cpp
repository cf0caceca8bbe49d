#include "server/client.h"

#include <httplib.h>

#include <chrono>
#include <thread>

namespace reorient::client {

json Reply::json_body() const { return json::parse(body, nullptr, /*allow_exceptions=*/false); }

std::string Reply::problem() const {
  const json j = json_body();
  if (j.is_object() && j.contains("title") && j.contains("detail"))
    return std::to_string(status) + " " + j["title"].get<std::string>() + ": " +
           j["detail"].get<std::string>();
  return std::to_string(status) + ": " + body.substr(0, 500);
}

bool SseParser::feed(const char* data, std::size_t n) {
  buf_.append(data, n);
  std::size_t start = 0;
  while (true) {
    const auto nl = buf_.find('\n', start);
    if (nl == std::string::npos) break;
    std::string l = buf_.substr(start, nl - start);
    if (!l.empty() && l.back() == '\r') l.pop_back();
    start = nl + 1;
    if (!line(l)) {
      buf_.erase(0, start);
      return false;
    }
  }
  buf_.erase(0, start);
  return true;
}

bool SseParser::line(const std::string& l) {
  if (l.empty()) {
    bool go_on = true;
    if (has_data_) {
      if (!cur_.id.empty()) last_id_ = cur_.id;
      go_on = on_event_(cur_);
    }
    cur_ = SseEvent();
    has_data_ = false;
    return go_on;
  }
  if (l[0] == ':') return true;
  const auto colon = l.find(':');
  const std::string field = l.substr(0, colon);
  std::string value = colon == std::string::npos ? "" : l.substr(colon + 1);
  if (!value.empty() && value[0] == ' ') value.erase(0, 1);
  if (field == "data") {
    if (has_data_) cur_.data += "\n";
    cur_.data += value;
    has_data_ = true;
  } else if (field == "event") {
    cur_.type = value;
  } else if (field == "id") {
    cur_.id = value;
  }
  return true;
}

ApiClient::ApiClient(const std::string& url, const std::string& token) : token_(token) {
  std::string rest = url;
  if (rest.rfind("http://", 0) != 0)
    throw ClientError("server URL must look like http://HOST:PORT, got \"" + url + "\"");
  rest = rest.substr(7);
  while (!rest.empty() && rest.back() == '/') rest.pop_back();
  if (rest.empty() || rest.find('/') != std::string::npos)
    throw ClientError("server URL must look like http://HOST:PORT, got \"" + url + "\"");
  cli_ = std::make_unique<httplib::Client>("http://" + rest);
  cli_->set_connection_timeout(5, 0);
  cli_->set_read_timeout(60, 0);
  cli_->set_write_timeout(10, 0);
}

ApiClient::~ApiClient() = default;

namespace {

httplib::Headers auth_headers(const std::string& token) {
  httplib::Headers h;
  if (!token.empty()) h.emplace("Authorization", "Bearer " + token);
  return h;
}

Reply to_reply(const httplib::Result& r, const std::string& what) {
  if (!r)
    throw ClientError(what + ": cannot reach the server (" + httplib::to_string(r.error()) + ")");
  return {r->status, r->body, r->get_header_value("Content-Type")};
}

}  // namespace

Reply ApiClient::get(const std::string& path) {
  return to_reply(cli_->Get(path.c_str(), auth_headers(token_)), "GET " + path);
}

Reply ApiClient::post(const std::string& path, const std::string& body,
                      const std::string& idempotency_key) {
  auto h = auth_headers(token_);
  if (!idempotency_key.empty()) h.emplace("Idempotency-Key", idempotency_key);
  return to_reply(cli_->Post(path.c_str(), h, body, "application/json"), "POST " + path);
}

Reply ApiClient::del(const std::string& path) {
  return to_reply(cli_->Delete(path.c_str(), auth_headers(token_)), "DELETE " + path);
}

void ApiClient::stream(const std::string& path,
                       const std::function<bool(const SseEvent&)>& on_event, int max_reconnects) {
  bool stopped = false;
  SseParser parser([&](const SseEvent& e) {
    if (!on_event(e)) stopped = true;
    return !stopped;
  });
  int failures = 0;
  while (true) {
    auto h = auth_headers(token_);
    h.emplace("Accept", "text/event-stream");
    if (!parser.last_id().empty()) h.emplace("Last-Event-ID", parser.last_id());
    int status = 0;
    std::string error_body;
    auto r = cli_->Get(
        path.c_str(), h,
        [&](const httplib::Response& res) {
          status = res.status;
          return true;
        },
        [&](const char* data, std::size_t n) {
          if (status != 200) {
            if (error_body.size() < 4096) error_body.append(data, n);
            return true;
          }
          failures = 0;
          return parser.feed(data, n);
        });
    if (stopped) return;
    if (r && status == 200) return;  // the server ended the stream: the job is over
    if (r && status != 200 && status != 503)
      throw ClientError(Reply{status, error_body, ""}.problem());
    if (++failures > max_reconnects)
      throw ClientError("event stream " + path + " kept failing (" +
                        (r ? std::to_string(status) : httplib::to_string(r.error())) + ")");
    std::this_thread::sleep_for(std::chrono::milliseconds(std::min(2000, 200 * failures)));
  }
}

}  // namespace reorient::client
