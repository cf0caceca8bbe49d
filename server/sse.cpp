#include "server/sse.h"

#include <set>
#include <sstream>

#include "server/app.h"
#include "server/handlers.h"
#include "server/problem.h"
#include "server/request_guard.h"

namespace reorient::api {
namespace {

constexpr int kBatch = 500;
constexpr auto kPoll = std::chrono::milliseconds(100);
constexpr int kMaxStoreFailures = 100;  // ~10 s of a failing store ends the stream

const std::set<std::string>& event_types() {
  static const std::set<std::string> t = {"metric",   "progress", "state",
                                          "snapshot", "artifact", "log"};
  return t;
}

std::vector<std::string> parse_types(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  std::string t;
  while (std::getline(ss, t, ',')) {
    if (t.empty()) continue;
    if (!event_types().count(t))
      throw ApiError(400,
                     "unknown event type \"" + t.substr(0, 40) +
                         "\" (metric, progress, state, snapshot, artifact, log)",
                     "types");
    out.push_back(t);
  }
  return out;
}

struct StreamState {
  std::int64_t job = 0;
  std::int64_t cursor = 0;
  std::vector<std::string> types;
  bool started = false;
  int failures = 0;
  std::uint64_t seen = 0;
  std::chrono::steady_clock::time_point last_write;
  std::shared_ptr<StreamHub::Slot> slot;
};

void append_event(std::string* out, const store::Event& e) {
  json data = e.data;
  if (data.is_object() && !data.contains("time") && e.type != "metric") data["time"] = e.time;
  if (e.type == "snapshot") add_snapshot_url(e.job_id, &data);
  *out += "id: " + std::to_string(e.id) + "\nevent: " + e.type +
          "\ndata: " + data.dump(-1, ' ', false, json::error_handler_t::replace) + "\n\n";
}

// One call of the chunked provider: send what is new, end after a terminal state, otherwise
// wait (bounded) for more. Returns false to drop the connection.
bool pump(App& app, StreamState& st, httplib::DataSink& sink) {
  if (!sink.is_writable()) return false;
  std::string out;
  if (!st.started) {
    out += "retry: 2000\n\n";
    st.started = true;
  }
  std::optional<store::State> state;
  std::vector<store::Event> events;
  try {
    state = app.store.job_state(st.job);  // read before the events: see store.h
    if (state) events = app.store.events_after(st.job, st.cursor, kBatch, st.types);
    st.failures = 0;
  } catch (const std::exception&) {
    if (++st.failures > kMaxStoreFailures) return false;
    app.hub.wait_for(kPoll, &st.seen);
    return true;
  }
  for (const auto& e : events) {
    append_event(&out, e);
    st.cursor = e.id;
  }
  const auto now = std::chrono::steady_clock::now();
  if (!out.empty()) {
    if (!sink.write(out.data(), out.size())) return false;
    st.last_write = now;
  }
  if (static_cast<int>(events.size()) == kBatch) return true;  // more are waiting
  if (!state || store::is_terminal(*state)) {
    sink.done();
    return true;
  }
  if (now - st.last_write >= std::chrono::duration<double>(app.options.heartbeat_s)) {
    static const char kBeat[] = ": keep-alive\n\n";
    if (!sink.write(kBeat, sizeof kBeat - 1)) return false;
    st.last_write = now;
  }
  app.hub.wait_for(kPoll, &st.seen);
  return true;
}

}  // namespace

StreamHub::Slot::~Slot() {
  std::lock_guard<std::mutex> lock(hub_->mu_);
  --hub_->active_;
}

std::shared_ptr<StreamHub::Slot> StreamHub::acquire() {
  std::lock_guard<std::mutex> lock(mu_);
  if (active_ >= max_) return nullptr;
  ++active_;
  return std::make_shared<Slot>(this);
}

void StreamHub::notify() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++generation_;
  }
  cv_.notify_all();
}

void StreamHub::wait_for(std::chrono::milliseconds timeout, std::uint64_t* seen) {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_for(lock, timeout, [&] { return generation_ != *seen; });
  *seen = generation_;
}

int StreamHub::active() {
  std::lock_guard<std::mutex> lock(mu_);
  return active_;
}

void stream_events(App& app, const httplib::Request& req, httplib::Response& res) {
  auto st = std::make_shared<StreamState>();
  st->job = existing_job_id(app, req);
  if (req.has_header("Last-Event-ID")) {
    const std::string v = req.get_header_value("Last-Event-ID");
    st->cursor = v.empty() ? 0 : parse_int_param(v, "Last-Event-ID", 0, (1LL << 53));
  } else if (req.has_param("last_event_id")) {
    st->cursor =
        parse_int_param(req.get_param_value("last_event_id"), "last_event_id", 0, (1LL << 53));
  }
  if (req.has_param("types")) st->types = parse_types(req.get_param_value("types"));
  st->slot = app.hub.acquire();
  if (!st->slot)
    throw ApiError(503, "too many event streams open (at most " + std::to_string(app.hub.max()) +
                            "); retry later")
        .header("Retry-After", "5");
  st->last_write = std::chrono::steady_clock::now();
  res.set_header("Cache-Control", "no-cache");
  res.set_header("X-Accel-Buffering", "no");
  res.set_chunked_content_provider(
      "text/event-stream", [&app, st](std::size_t, httplib::DataSink& sink) {
        try {
          return pump(app, *st, sink);
        } catch (...) {
          return false;  // never let an exception escape into httplib's worker
        }
      });
}

}  // namespace reorient::api
