// The job process's side of the store: everything a running job publishes (metrics, progress,
// log lines, snapshots, artifacts) is buffered and committed in batches, one transaction every
// `flush_interval` or as soon as `max_batch` rows are waiting (or a snapshot, which viewers wait
// for), so a job can log thousands of metrics per second. A committed row survives any kill of
// the server or of the job.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "server/store.h"

namespace reorient::store {

class JobWriter {
 public:
  struct Options {
    std::chrono::milliseconds flush_interval{100};
    std::size_t max_batch = 256;
    int snapshots_kept_per_name = 50;  ///< older payloads of one name are deleted
  };

  JobWriter(Store& store, std::int64_t job_id, Options options);
  JobWriter(Store& store, std::int64_t job_id) : JobWriter(store, job_id, Options()) {}
  ~JobWriter();
  JobWriter(const JobWriter&) = delete;
  JobWriter& operator=(const JobWriter&) = delete;

  void metric(std::int64_t step, const std::string& name, double value);
  void progress(double fraction, const std::string& message, std::optional<double> eta_s);
  void log(const std::string& line);
  /// `path`: the payload file relative to the run directory.
  void snapshot(const std::string& kind, const std::string& name, std::int64_t step,
                const std::string& mime, const std::string& path, std::int64_t size);
  /// `path` relative to artifacts/; paths under checkpoints/ also become the job's checkpoint
  /// (`absolute` is what a resumed run receives as resume_from).
  void artifact(const std::string& path, std::int64_t size, const std::string& absolute);

  /// True once the store says the job was asked to stop (checked at every flush).
  bool cancel_requested() const { return cancel_.load(); }

  /// Stops the flusher, commits what is pending and the final state in one transaction.
  /// False when the job was no longer `running` in the store.
  bool finish(const Finish& f);

 private:
  struct Item {
    enum Type { kMetric, kLog, kSnapshot, kArtifact };
    Item(Type t, double at) : type(t), time(at) {}
    Type type;
    double time;
    std::int64_t step = 0, size = 0;
    double value = 0;
    std::string name, text, kind, mime;
  };

  void loop();
  /// Commits the pending rows (and the final state when `fin`); returns apply_finish's result.
  bool flush(const Finish* fin);
  void prune_snapshots(Db& db, const std::vector<std::string>& names,
                       std::vector<std::string>* files);

  Store& store_;
  std::int64_t job_id_;
  Options options_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Item> pending_;
  std::optional<Progress> progress_;
  bool stop_ = false;
  bool urgent_ = false;  ///< a snapshot is waiting: flush without waiting for the interval
  std::atomic<bool> cancel_{false};
  std::mutex flush_mu_;
  bool finished_ = false;
  std::thread thread_;
};

}  // namespace reorient::store
