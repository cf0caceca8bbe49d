#include "server/job_writer.h"

#include <cstdio>
#include <set>
#include <system_error>

namespace reorient::store {
namespace {

constexpr std::size_t kMaxPending = 2'000'000;  // rows kept while the database is unwritable

struct SeriesUpdate {
  std::int64_t count = 0, last_step = 0;
  double last_value = 0;
};

}  // namespace

JobWriter::JobWriter(Store& store, std::int64_t job_id, Options options)
    : store_(store), job_id_(job_id), options_(options) {
  thread_ = std::thread([this] { loop(); });
}

JobWriter::~JobWriter() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  try {
    if (!finished_) flush(nullptr);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reorient: job %lld: store write failed: %s\n",
                 static_cast<long long>(job_id_), e.what());
  }
}

void JobWriter::metric(std::int64_t step, const std::string& name, double value) {
  std::lock_guard<std::mutex> lock(mu_);
  if (pending_.size() >= kMaxPending) return;  // the store is unreachable; the CSV still has it
  Item it(Item::kMetric, now());
  it.step = step;
  it.name = name;
  it.value = value;
  pending_.push_back(std::move(it));
  if (pending_.size() >= options_.max_batch) cv_.notify_one();
}

void JobWriter::progress(double fraction, const std::string& message, std::optional<double> eta_s) {
  std::lock_guard<std::mutex> lock(mu_);
  progress_ = Progress{fraction, message, eta_s};
}

void JobWriter::log(const std::string& line) {
  std::lock_guard<std::mutex> lock(mu_);
  if (pending_.size() >= kMaxPending) return;
  Item it(Item::kLog, now());
  it.text = line;
  pending_.push_back(std::move(it));
  if (pending_.size() >= options_.max_batch) cv_.notify_one();
}

void JobWriter::snapshot(const std::string& kind, const std::string& name, std::int64_t step,
                         const std::string& mime, const std::string& path, std::int64_t size) {
  std::lock_guard<std::mutex> lock(mu_);
  Item it(Item::kSnapshot, now());
  it.kind = kind;
  it.name = name;
  it.step = step;
  it.mime = mime;
  it.text = path;
  it.size = size;
  pending_.push_back(std::move(it));
  urgent_ = true;  // viewers wait for snapshots: commit now, not at the next interval
  cv_.notify_one();
}

void JobWriter::artifact(const std::string& path, std::int64_t size, const std::string& absolute) {
  std::lock_guard<std::mutex> lock(mu_);
  Item it(Item::kArtifact, now());
  it.name = path;
  it.size = size;
  it.text = absolute;
  pending_.push_back(std::move(it));
  cv_.notify_one();
}

void JobWriter::loop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!stop_) {
    cv_.wait_for(lock, options_.flush_interval,
                 [&] { return stop_ || urgent_ || pending_.size() >= options_.max_batch; });
    if (stop_) break;
    urgent_ = false;
    lock.unlock();
    try {
      flush(nullptr);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "reorient: job %lld: store write failed (will retry): %s\n",
                   static_cast<long long>(job_id_), e.what());
    }
    lock.lock();
  }
}

bool JobWriter::finish(const Finish& f) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  // The final commit carries the result: retry a store that stays locked for a while.
  for (int attempt = 1;; ++attempt) {
    try {
      const bool changed = flush(&f);
      finished_ = true;
      return changed;
    } catch (const StoreBusy& e) {
      if (attempt >= 5) throw;
      std::fprintf(stderr, "reorient: job %lld: %s; retrying\n", static_cast<long long>(job_id_),
                   e.what());
      std::this_thread::sleep_for(std::chrono::seconds(1));
    }
  }
}

bool JobWriter::flush(const Finish* fin) {
  std::lock_guard<std::mutex> flush_lock(flush_mu_);
  std::vector<Item> items;
  std::optional<Progress> prog;
  {
    std::lock_guard<std::mutex> lock(mu_);
    items.swap(pending_);
    prog.swap(progress_);
  }
  std::vector<std::string> stale_files;
  bool changed = false;
  try {
    auto c = store_.conn();
    Txn t(*c);
    std::map<std::string, SeriesUpdate> series;
    std::set<std::string> snapshot_names;
    auto ins_snap = c->prepare(
        "INSERT INTO snapshots(job_id, kind, name, step, mime, path, size, time) "
        "VALUES(?, ?, ?, ?, ?, ?, ?, ?)");
    auto ins_art = c->prepare(
        "INSERT INTO artifacts(job_id, path, size, time) VALUES(?1, ?2, ?3, ?4) "
        "ON CONFLICT(job_id, path) DO UPDATE SET size = ?3, time = ?4");
    for (const Item& it : items) {
      switch (it.type) {
        case Item::kMetric: {
          const double value = it.value;
          insert_metric(*c, job_id_, it.step, it.name, value, it.time);
          auto& s = series[it.name];
          ++s.count;
          s.last_step = it.step;
          s.last_value = value;
          break;
        }
        case Item::kLog:
          insert_event(*c, job_id_, "log", it.time, {{"line", it.text}});
          break;
        case Item::kSnapshot: {
          ins_snap.reset();
          ins_snap.bind(1, job_id_).bind(2, it.kind).bind(3, it.name).bind(4, it.step);
          ins_snap.bind(5, it.mime).bind(6, it.text).bind(7, it.size).bind(8, it.time);
          ins_snap.run();
          SnapshotInfo info;
          info.id = c->last_insert_id();
          info.job_id = job_id_;
          info.kind = it.kind;
          info.name = it.name;
          info.step = it.step;
          info.mime = it.mime;
          info.size = it.size;
          info.time = it.time;
          insert_event(*c, job_id_, "snapshot", it.time, info.to_json());
          snapshot_names.insert(it.name);
          break;
        }
        case Item::kArtifact: {
          ins_art.reset();
          ins_art.bind(1, job_id_).bind(2, it.name).bind(3, it.size).bind(4, it.time);
          ins_art.run();
          insert_event(*c, job_id_, "artifact", it.time, {{"path", it.name}, {"size", it.size}});
          if (it.name.rfind("checkpoints/", 0) == 0) {
            auto u = c->prepare("UPDATE jobs SET checkpoint = ? WHERE id = ?");
            u.bind(1, it.text).bind(2, job_id_);
            u.run();
          }
          break;
        }
      }
    }
    for (const auto& [name, s] : series) {
      auto u = c->prepare(
          "INSERT INTO metric_series(job_id, name, count, last_step, last_value) "
          "VALUES(?1, ?2, ?3, ?4, ?5) ON CONFLICT(job_id, name) DO UPDATE SET "
          "count = count + ?3, last_step = ?4, last_value = ?5");
      u.bind(1, job_id_).bind(2, name).bind(3, s.count).bind(4, s.last_step).bind(5, s.last_value);
      u.run();
    }
    if (prog) {
      auto u = c->prepare("UPDATE jobs SET progress = ?, message = ?, eta_s = ? WHERE id = ?");
      u.bind(1, prog->fraction).bind(2, prog->message).bind(3, prog->eta_s).bind(4, job_id_);
      u.run();
      json ev = {{"fraction", prog->fraction}, {"message", prog->message}};
      ev["eta_s"] = prog->eta_s ? json(*prog->eta_s) : json(nullptr);
      insert_event(*c, job_id_, "progress", now(), ev);
    }
    prune_snapshots(*c, {snapshot_names.begin(), snapshot_names.end()}, &stale_files);
    if (fin) changed = apply_finish(*c, job_id_, {State::kRunning}, *fin);
    auto q = c->prepare("SELECT cancel_requested FROM jobs WHERE id = ?");
    q.bind(1, job_id_);
    if (q.step() && q.i64(0) != 0) cancel_.store(true);
    t.commit();
  } catch (...) {
    // Keep the rows for the next attempt, in their original order.
    std::lock_guard<std::mutex> lock(mu_);
    items.insert(items.end(), std::make_move_iterator(pending_.begin()),
                 std::make_move_iterator(pending_.end()));
    pending_.swap(items);
    if (!progress_) progress_ = prog;
    throw;
  }
  for (const auto& f : stale_files) {
    std::error_code ec;
    std::filesystem::remove(store_.run_dir(job_id_) / f, ec);
  }
  return changed;
}

void JobWriter::prune_snapshots(Db& db, const std::vector<std::string>& names,
                                std::vector<std::string>* files) {
  for (const auto& name : names) {
    auto q = db.prepare(
        "SELECT id, path FROM snapshots WHERE job_id = ? AND name = ? ORDER BY id DESC "
        "LIMIT -1 OFFSET ?");
    q.bind(1, job_id_).bind(2, name).bind(3, options_.snapshots_kept_per_name);
    std::vector<std::int64_t> ids;
    while (q.step()) {
      ids.push_back(q.i64(0));
      files->push_back(q.text(1));
    }
    for (auto id : ids) {
      auto d = db.prepare("DELETE FROM snapshots WHERE id = ?");
      d.bind(1, id);
      d.run();
    }
  }
}

}  // namespace reorient::store
