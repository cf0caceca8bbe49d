// `reorient serve`: the HTTP/JSON front of the engines.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "engine/jobs/registry.h"

namespace reorient {

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;  ///< 0: any free port (see HttpServer::port())
  std::filesystem::path data_dir = "data";
  int max_jobs = 1;
  std::string token;  ///< Bearer token; required when host is not loopback
  bool public_read = false;
  std::filesystem::path web_dir;      ///< built dashboard (web/dist); empty: embedded page
  std::filesystem::path configs_dir;  ///< preset specs (*.json) listed by GET /api/presets
  std::filesystem::path models_dir;   ///< shipped models (jobs may read them)
  /// Folders a submitted job's path fields may name, beside data_dir, configs_dir and
  /// models_dir (server/path_guard.h); each must be an existing directory.
  std::vector<std::filesystem::path> allow_paths;
  std::size_t max_body_bytes = 1 << 20;
  double grace_s = 10.0;                 ///< cancel: SIGTERM, then SIGKILL after this long
  int max_streams = 32;                  ///< concurrent SSE streams; 503 beyond
  double heartbeat_s = 15.0;             ///< SSE comment line when nothing else was sent
  std::vector<std::string> allow_hosts;  ///< extra names accepted in Host / Origin
  std::filesystem::path executable;      ///< binary that runs jobs; empty: this executable
  JobLimits job_limits;                  ///< the most a job may use (server/process.h; 0: none)
};

/// Throws std::invalid_argument naming the option when the options are unsafe or invalid
/// (e.g. a non-loopback host without a token).
void check_server_options(const ServerOptions& options);

class HttpServer {
 public:
  explicit HttpServer(ServerOptions options);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  /// Binds (throws std::runtime_error naming host:port on failure); returns the bound port.
  int bind();
  /// Re-attaches or interrupts the jobs a previous server left running, starts the scheduler
  /// and serves until stop() (blocking). Job processes outlive the server.
  void serve();
  /// Makes serve() return; safe to call from a signal handler or another thread.
  void stop();
  int port() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace reorient
