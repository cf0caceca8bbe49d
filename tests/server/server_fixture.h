// Helpers of the server tests: a real `reorient serve` child on a free loopback port with a
// temporary data directory, bounded waits, an SSE reader, and a FIFO that makes an
// assets.sample job wait (its mesh_path blocks in open() until the test feeds the mesh), so
// tests can hold a real job in `running` for as long as they need.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <poll.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/fs.h"
#include "server/client.h"
#include "server/store.h"

namespace reorient::testing {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

inline fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("reorient_server_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// Polls `pred` every 20 ms until it holds or `timeout_s` passed; returns its last value.
inline bool wait_until(const std::function<bool()>& pred, double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

inline bool pid_alive(pid_t pid) { return pid > 0 && ::kill(pid, 0) == 0; }

/// A cube as a Wavefront OBJ (what the FIFO feeds).
inline const char* cube_obj() {
  return "v -0.03 -0.03 -0.03\nv 0.03 -0.03 -0.03\nv 0.03 0.03 -0.03\nv -0.03 0.03 -0.03\n"
         "v -0.03 -0.03 0.03\nv 0.03 -0.03 0.03\nv 0.03 0.03 0.03\nv -0.03 0.03 0.03\n"
         "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\n"
         "f 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";
}

/// A named pipe used as an assets.sample mesh_path: the job blocks until feed().
class MeshGate {
 public:
  explicit MeshGate(fs::path path) : path_(std::move(path)) {
    fs::remove(path_);
    if (::mkfifo(path_.c_str(), 0644) != 0) ADD_FAILURE() << "mkfifo " << path_;
  }
  const fs::path& path() const { return path_; }
  /// Opens the write end (waits for the job to open the read end) and writes the mesh.
  bool feed(const std::string& content = cube_obj(), double timeout_s = 20) {
    int fd = -1;
    wait_until([&] { return (fd = ::open(path_.c_str(), O_WRONLY | O_NONBLOCK)) >= 0; }, timeout_s);
    if (fd < 0) return false;
    ::fcntl(fd, F_SETFL, 0);
    const bool ok =
        ::write(fd, content.data(), content.size()) == static_cast<ssize_t>(content.size());
    ::close(fd);
    return ok;
  }
  /// Replaces the pipe by a regular OBJ file (for a resumed job).
  void make_regular() {
    fs::remove(path_);
    write_file_atomic(path_, cube_obj());
  }

 private:
  fs::path path_;
};

/// `reorient serve --port 0 --data DIR --allow-path DIR/.. ...` as a child; the port is read from its first line.
class ServerProcess {
 public:
  ServerProcess(fs::path data, std::vector<std::string> extra = {})
      : data_(std::move(data)), extra_(std::move(extra)) {
    start();
  }
  ~ServerProcess() {
    stop();
    kill_jobs();
  }

  void start() {
    int out[2];
    if (::pipe(out) != 0) throw std::runtime_error("pipe");
    // The test's own folder (the data directory's parent) holds its meshes and gates.
    std::vector<std::string> args = {REORIENT_BINARY, "serve", "--port", "0", "--data",
                                     data_.string(), "--allow-path", data_.parent_path().string()};
    args.insert(args.end(), extra_.begin(), extra_.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(out[1], STDOUT_FILENO);
      ::close(out[0]);
      ::close(out[1]);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(out[1]);
    std::string line;
    const auto end = Clock::now() + std::chrono::seconds(30);
    char ch;
    while (Clock::now() < end) {
      pollfd p{out[0], POLLIN, 0};
      if (::poll(&p, 1, 200) <= 0) continue;
      if (::read(out[0], &ch, 1) != 1 || ch == '\n') break;
      line += ch;
    }
    ::close(out[0]);
    const auto pos = line.find("127.0.0.1:");
    if (pos == std::string::npos) throw std::runtime_error("server did not start: " + line);
    port_ = std::stoi(line.substr(pos + 10));
  }

  /// SIGTERM and wait (the server returns; job processes keep running).
  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    int st;
    if (!wait_until([&] { return ::waitpid(pid_, &st, WNOHANG) == pid_; }, 15)) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, &st, 0);
    }
    pid_ = -1;
  }
  /// SIGKILL, as a crash would.
  void kill9() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    int st;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
  }
  /// Kills the job processes the store still lists as running (cleanup after a failed test).
  void kill_jobs() {
    if (!fs::exists(data_ / "reorient.db")) return;
    try {
      store::Store s(data_);
      for (const auto& j : s.jobs_in_state(store::State::kRunning))
        if (j.pid && *j.pid > 1) ::kill(static_cast<pid_t>(*j.pid), SIGKILL);
    } catch (const std::exception&) {
    }
  }

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_connection_timeout(5, 0);
    c.set_read_timeout(30, 0);
    return c;
  }

 private:
  fs::path data_;
  std::vector<std::string> extra_;
  pid_t pid_ = -1;
  int port_ = -1;
};

inline json get_json(httplib::Client& c, const std::string& path, const httplib::Headers& h = {}) {
  auto r = c.Get(path.c_str(), h);
  if (!r) return json();
  return json::parse(r->body, nullptr, false);
}

inline std::int64_t submit(httplib::Client& c, const json& spec, const httplib::Headers& h = {}) {
  auto r = c.Post("/api/jobs", h, spec.dump(), "application/json");
  if (!r || r->status != 201) {
    ADD_FAILURE() << "submit failed: " << (r ? r->status : -1) << " " << (r ? r->body : "");
    return -1;
  }
  return json::parse(r->body)["id"].get<std::int64_t>();
}

inline std::string job_state(httplib::Client& c, std::int64_t id) {
  const json j = get_json(c, "/api/jobs/" + std::to_string(id));
  return j.is_object() && j.contains("state") ? j["state"].get<std::string>() : "";
}

inline bool wait_state(httplib::Client& c, std::int64_t id, const std::string& state,
                       double timeout_s = 30) {
  return wait_until([&] { return job_state(c, id) == state; }, timeout_s);
}

/// Reads an SSE stream until it ends, `max_events` arrived or `timeout_s` passed.
inline std::vector<client::SseEvent> read_events(int port, const std::string& path,
                                                 std::size_t max_events, double timeout_s,
                                                 const httplib::Headers& headers = {},
                                                 int* status = nullptr) {
  std::vector<client::SseEvent> out;
  httplib::Client c("127.0.0.1", port);
  c.set_connection_timeout(5, 0);
  c.set_read_timeout(static_cast<time_t>(timeout_s) + 1, 0);
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  client::SseParser parser([&](const client::SseEvent& e) {
    out.push_back(e);
    return out.size() < max_events;
  });
  auto r = c.Get(
      path.c_str(), headers,
      [&](const httplib::Response& res) {
        if (status) *status = res.status;
        return res.status == 200;
      },
      [&](const char* d, std::size_t n) { return parser.feed(d, n) && Clock::now() < end; });
  (void)r;
  return out;
}

}  // namespace reorient::testing
