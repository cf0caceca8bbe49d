// Server-sent events: GET /api/jobs/{id}/events tails the job's events in the store.
//
//   retry: 2000
//
//   id: <event row id>
//   event: metric | progress | state | snapshot | artifact | log
//   data: <JSON on one line>
//
// `Last-Event-ID` (or ?last_event_id=) resumes after that id, so a reconnecting client misses
// nothing; ?types=metric,state filters. A comment line is sent when nothing else was for
// `heartbeat_s`. The stream ends once the job is terminal and every event is sent.
//
// Each stream holds one httplib worker for its lifetime; StreamHub bounds their number (503 with
// Retry-After beyond it) and wakes them when the server itself writes events. Events written by
// job processes are picked up by polling the store every 100 ms.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>

namespace reorient::api {

class StreamHub {
 public:
  explicit StreamHub(int max_streams) : max_(max_streams) {}

  /// Releases its place when destroyed.
  class Slot {
   public:
    explicit Slot(StreamHub* hub) : hub_(hub) {}
    ~Slot();
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;

   private:
    StreamHub* hub_;
  };
  /// nullptr when max_streams streams are open.
  std::shared_ptr<Slot> acquire();

  /// Wakes every waiting stream.
  void notify();
  /// Waits for notify() (a generation newer than *seen) or the timeout.
  void wait_for(std::chrono::milliseconds timeout, std::uint64_t* seen);

  int active();
  int max() const { return max_; }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  int active_ = 0;
  const int max_;
  std::uint64_t generation_ = 0;
};

}  // namespace reorient::api
