#include "server/store_context.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <system_error>

#include "engine/core/fs.h"
#include "server/process.h"

namespace reorient {
namespace {

RunDirContext::Options dir_options(const store::Job& job) {
  RunDirContext::Options o;
  o.progress_bar = false;
  o.echo_log = false;  // stdout/stderr of the job process already go to log.txt
  if (job.resume_from) o.resume_from = std::filesystem::path(*job.resume_from);
  return o;
}

const char* kind_name(Snapshot::Kind k) {
  switch (k) {
    case Snapshot::Kind::kCloud:
      return "cloud";
    case Snapshot::Kind::kFrame:
      return "frame";
    case Snapshot::Kind::kPlot:
      return "plot";
  }
  return "plot";
}

std::string extension(const Snapshot& s) {
  if (s.mime == "image/png") return ".png";
  if (s.mime == "image/jpeg") return ".jpg";
  if (s.mime == "application/json") return ".json";
  if (s.mime == "application/x-reorient-cloud") return ".rcld";
  return ".bin";
}

std::string safe_name(const std::string& name) {
  std::string out;
  for (char c : name.substr(0, 80))
    out += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') ? c : '_';
  return out.empty() ? "snapshot" : out;
}

bool is_relative_inside(const std::string& p) {
  if (p.empty() || p[0] == '/') return false;
  for (const auto& part : std::filesystem::path(p))
    if (part == "..") return false;
  return true;
}

}  // namespace

StoreRunContext::StoreRunContext(store::Store& store, const store::Job& job, const JobSpec& spec)
    : store_(store),
      job_id_(job.id),
      attempt_(job.attempt),
      resume_from_(dir_options(job).resume_from),
      dir_(store.run_dir(job.id), spec, dir_options(job)),
      writer_(store, job.id),
      start_(std::chrono::steady_clock::now()) {}

void StoreRunContext::metric(std::int64_t step, std::string_view name, double value) {
  dir_.metric(step, name, value);
  writer_.metric(step, std::string(name), value);
}

void StoreRunContext::progress(double fraction, std::string_view message) {
  dir_.progress(fraction, message);
  const double f = std::clamp(fraction, 0.0, 1.0);
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::optional<double> eta;
  if (f > 1e-6) eta = elapsed * (1.0 - f) / f;
  writer_.progress(f, std::string(message), eta);
}

void StoreRunContext::log(std::string_view line) {
  dir_.log(line);
  writer_.log(std::string(line));
}

void StoreRunContext::snapshot(const Snapshot& snap) {
  dir_.snapshot(snap);
  const std::string rel = "snapshots/a" + std::to_string(attempt_) + "-" +
                          std::to_string(++snapshot_seq_) + "-" + safe_name(snap.name) +
                          extension(snap);
  write_file_atomic(store_.run_dir(job_id_) / rel, snap.bytes);
  writer_.snapshot(kind_name(snap.kind), snap.name, snap.step, snap.mime, rel,
                   static_cast<std::int64_t>(snap.bytes.size()));
}

void StoreRunContext::artifact(const std::string& relative_path) {
  dir_.artifact(relative_path);
  if (!is_relative_inside(relative_path)) {
    log("warning: artifact path \"" + relative_path + "\" is not inside artifacts/; not indexed");
    return;
  }
  const auto abs = artifacts_dir() / relative_path;
  std::error_code ec;
  const auto size = std::filesystem::file_size(abs, ec);
  writer_.artifact(relative_path, ec ? 0 : static_cast<std::int64_t>(size), abs.string());
}

void StoreRunContext::summary(const json& figures) { dir_.summary(figures); }

std::vector<json> StoreRunContext::take_controls() {
  std::vector<json> out;
  try {
    for (auto& c : store_.controls_after(job_id_, last_control_, 64)) {
      last_control_ = c.id;
      if (!c.body.is_discarded()) out.push_back({{"id", c.id}, {"control", std::move(c.body)}});
    }
  } catch (const std::exception& e) {  // a busy or failing store: the controls wait for the next call
    dir_.log(std::string("warning: cannot read controls: ") + e.what());
  }
  return out;
}

bool StoreRunContext::should_stop() const {
  return dir_.should_stop() || writer_.cancel_requested();
}

bool StoreRunContext::finish(store::State state, const std::string& error, int exit_status) {
  dir_.finish(enum_name(state), error);
  store::Finish f;
  f.state = state;
  if (!error.empty()) f.error = error;
  f.exit_status = exit_status;
  if (state == store::State::kFailed) {
    std::fflush(stderr);  // the job's stderr is log.txt: keep its last lines with the result
    f.log_tail = log_tail(dir_.dir() / "log.txt");
  }
  try {
    f.summary = json::parse(read_file(dir_.dir() / "summary.json"));
  } catch (const std::exception&) {
    f.summary = dir_.figures();
  }
  return writer_.finish(f);
}

}  // namespace reorient
