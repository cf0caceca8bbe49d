#include "engine/jobs/run_dir.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>

#include "engine/core/fs.h"

namespace reorient {
namespace {

double unix_time() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  char buf[32];
  const long t = std::lround(s);
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  else if (t >= 60) std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%lds", t);
  return buf;
}

std::string extension_for(const Snapshot& s) {
  if (s.mime == "image/png") return ".png";
  if (s.mime == "image/jpeg") return ".jpg";
  if (s.mime == "application/json") return ".json";
  if (s.kind == Snapshot::Kind::kCloud) return ".rcld";
  return ".bin";
}

}  // namespace

std::atomic<bool> RunDirContext::stop_requested_{false};

RunDirContext::RunDirContext(std::filesystem::path dir, const JobSpec& spec, Options options)
    : dir_(std::move(dir)), options_(std::move(options)) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir_ / "artifacts", ec);
  if (ec) throw std::runtime_error("cannot create run directory " + dir_.string() + ": " + ec.message());
  write_file_atomic(dir_ / "spec.json", spec.to_json().dump(2) + "\n");
  const bool fresh = !fs::exists(dir_ / "metrics.csv");
  metrics_ = std::fopen((dir_ / "metrics.csv").c_str(), "a");
  log_ = std::fopen((dir_ / "log.txt").c_str(), "a");
  if (!metrics_ || !log_) throw std::runtime_error("cannot open files in " + dir_.string());
  if (fresh) std::fputs("step,name,value,wall_time\n", metrics_);
  start_ = last_draw_ = std::chrono::steady_clock::now();
}

RunDirContext::~RunDirContext() {
  if (metrics_) std::fclose(metrics_);
  if (log_) std::fclose(log_);
}

void RunDirContext::metric(std::int64_t step, std::string_view name, double value) {
  std::lock_guard<std::mutex> lock(mu_);
  // Metric names are identifiers chosen by engines; keep the CSV unambiguous anyway.
  std::string n(name);
  for (char& c : n)
    if (c == ',' || c == '\n' || c == '"') c = '_';
  std::fprintf(metrics_, "%lld,%s,%.9g,%.3f\n", static_cast<long long>(step), n.c_str(), value,
               unix_time());
  std::fflush(metrics_);
}

void RunDirContext::progress(double fraction, std::string_view message) {
  std::lock_guard<std::mutex> lock(mu_);
  fraction_ = std::clamp(fraction, 0.0, 1.0);
  message_ = std::string(message);
  const auto now = std::chrono::steady_clock::now();
  if (options_.progress_bar &&
      (now - last_draw_ > std::chrono::milliseconds(100) || fraction_ >= 1.0)) {
    last_draw_ = now;
    draw_bar(false);
  }
}

void RunDirContext::draw_bar(bool final) {
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(fraction_ * kWidth + 0.5);
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double eta = fraction_ > 1e-6 ? elapsed * (1.0 - fraction_) / fraction_ : NAN;
  std::string bar(filled, '#');
  bar.resize(kWidth, '.');
  std::string msg = message_.substr(0, 60);
  std::fprintf(stderr, "\r\033[2K[%s] %5.1f%% %s ETA %s  %s", bar.c_str(), 100.0 * fraction_,
               format_duration(elapsed).c_str(), format_duration(eta).c_str(), msg.c_str());
  if (final) std::fputc('\n', stderr);
  std::fflush(stderr);
}

void RunDirContext::log(std::string_view line) {
  std::lock_guard<std::mutex> lock(mu_);
  std::fprintf(log_, "%.*s\n", static_cast<int>(line.size()), line.data());
  std::fflush(log_);
  if (options_.echo_log) {
    if (options_.progress_bar) std::fputs("\r\033[2K", stderr);
    std::fprintf(stderr, "%.*s\n", static_cast<int>(line.size()), line.data());
    if (options_.progress_bar) draw_bar(false);
  }
}

void RunDirContext::snapshot(const Snapshot& snap) {
  std::string safe;
  for (char c : snap.name) safe += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') ? c : '_';
  if (safe.empty()) safe = "snapshot";
  const auto path = dir_ / "artifacts" / "snapshots" / (safe + extension_for(snap));
  write_file_atomic(path, snap.bytes);
}

void RunDirContext::artifact(const std::string& relative_path) {
  (void)relative_path;  // the CLI backend keeps no index: the files are in artifacts/
}

void RunDirContext::summary(const json& figures) {
  std::lock_guard<std::mutex> lock(mu_);
  for (auto it = figures.begin(); it != figures.end(); ++it) figures_[it.key()] = it.value();
}

bool RunDirContext::should_stop() const { return stop_requested_.load(); }

void RunDirContext::finish(const std::string& status, const std::string& error) {
  std::lock_guard<std::mutex> lock(mu_);
  if (options_.progress_bar) draw_bar(true);
  json out = json::object();
  out["status"] = status;
  if (!error.empty()) out["error"] = error;
  out["elapsed_s"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  for (auto it = figures_.begin(); it != figures_.end(); ++it) out[it.key()] = it.value();
  write_file_atomic(dir_ / "summary.json", out.dump(2) + "\n");
}

void RunDirContext::request_stop() { stop_requested_.store(true); }
void RunDirContext::reset_stop() { stop_requested_.store(false); }

}  // namespace reorient
