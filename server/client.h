// A small client of the reorient HTTP API (httplib::Client) for the CLI's submit / status /
// watch / cancel commands: JSON requests with the Bearer token, and a server-sent-events reader
// that reconnects with Last-Event-ID.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

#include "engine/core/config.h"

namespace httplib {
class Client;
}

namespace reorient::client {

/// The server could not be reached or answered something unexpected.
struct ClientError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Reply {
  int status = 0;
  std::string body, content_type;
  /// The body as JSON (null when it is not JSON).
  json json_body() const;
  /// "404 Not Found: no job 7" from a problem response, else the status and body.
  std::string problem() const;
};

struct SseEvent {
  std::string id, type = "message", data;
};

/// Incremental text/event-stream parser (WHATWG rules: `field: value` lines, blank line ends an
/// event, `:` comments, multi-line data joined with \n).
class SseParser {
 public:
  explicit SseParser(std::function<bool(const SseEvent&)> on_event)
      : on_event_(std::move(on_event)) {}
  /// Feeds a chunk; false once a callback asked to stop.
  bool feed(const char* data, std::size_t n);
  const std::string& last_id() const { return last_id_; }

 private:
  bool line(const std::string& l);
  std::function<bool(const SseEvent&)> on_event_;
  std::string buf_, last_id_;
  SseEvent cur_;
  bool has_data_ = false;
};

class ApiClient {
 public:
  /// `url`: http://host:port (a trailing / is fine). Throws ClientError for other forms.
  ApiClient(const std::string& url, const std::string& token);
  ~ApiClient();

  Reply get(const std::string& path);
  Reply post(const std::string& path, const std::string& body,
             const std::string& idempotency_key = "");
  Reply del(const std::string& path);

  /// Follows an SSE stream until it ends or `on_event` returns false; reconnects (with
  /// Last-Event-ID) up to `max_reconnects` times in a row when the connection drops. Throws
  /// ClientError when the server refuses the stream.
  void stream(const std::string& path, const std::function<bool(const SseEvent&)>& on_event,
              int max_reconnects = 20);

 private:
  std::unique_ptr<httplib::Client> cli_;
  std::string token_;
};

}  // namespace reorient::client
