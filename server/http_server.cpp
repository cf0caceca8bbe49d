#include "server/http_server.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "server/app.h"
#include "server/problem.h"
#include "server/process.h"
#include "server/routes.h"

namespace reorient {
namespace {

constexpr int kRestWorkers = 16;  // pool = max SSE streams + this, so REST never starves

bool is_loopback(const std::string& host) {
  return host == "127.0.0.1" || host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

// httplib applies a request's Range header to every routed response, problem documents
// included. The Request it hands to the hooks is its own non-const object, so adjusting it
// (here and in gate()) through const_cast is well-defined.
void no_ranges(const httplib::Request& req) { const_cast<httplib::Request&>(req).ranges.clear(); }

// The security gate and the 404/405 logic, before httplib reads a body or dispatches.
httplib::Server::HandlerResponse gate(api::App& app, const httplib::Request& req,
                                      httplib::Response& res) {
  try {
    // RFC 9112 6.3: a request with neither Content-Length nor Transfer-Encoding has no body.
    // httplib 0.11 would instead read it until the read timeout (`curl -X POST` without -d).
    if (req.method != "GET" && req.method != "HEAD" && !req.has_header("Content-Length") &&
        !req.has_header("Transfer-Encoding"))
      const_cast<httplib::Request&>(req).headers.emplace("Content-Length", "0");
    std::string allow;
    const api::Route* route = api::match_route(req.method, req.path, &allow);
    const bool is_api = req.path.rfind("/api/", 0) == 0 || req.path == "/api";
    app.security.check(
        req, route ? route->access : (is_api ? api::Access::kRead : api::Access::kPublic));
    if (!route && !allow.empty())
      throw api::ApiError(405, req.method + " is not allowed on " + req.path.substr(0, 200) +
                                   " (allowed: " + allow + ")")
          .header("Allow", allow);
    if (!route) throw api::ApiError(404, "no such resource: " + req.path.substr(0, 200));
    if (req.get_header_value("Range").find(',') != std::string::npos)
      throw api::ApiError(416, "multiple byte ranges are not supported");
    return httplib::Server::HandlerResponse::Unhandled;
  } catch (...) {
    api::map_exception(std::current_exception(), res);
    res.set_header("Connection", "close");  // a request body, if any, was not read
    no_ranges(req);
    return httplib::Server::HandlerResponse::Handled;
  }
}

void register_routes(httplib::Server& s, api::App& app) {
  for (const auto& r : api::routes()) {
    const std::string re = api::route_regex(r.path);
    const api::Handler h = r.handler;
    auto call = [&app, h](const httplib::Request& req, httplib::Response& res) {
      h(app, req, res);
    };
    const std::string m = r.method;
    if (m == "GET")
      s.Get(re, call);
    else if (m == "POST")
      s.Post(re, call);
    else if (m == "DELETE")
      s.Delete(re, call);
    else if (m == "PUT")
      s.Put(re, call);
    else
      throw std::logic_error("route table: unsupported method " + m);
  }
}

// One server per data directory: a second one would start every queued job twice.
int lock_data_dir(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  const auto path = dir / "server.lock";
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0)
    throw std::runtime_error("cannot open " + path.string() + ": " + std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    throw std::runtime_error("another reorient server is using " + dir.string());
  }
  return fd;
}

}  // namespace

void check_server_options(const ServerOptions& o) {
  if (o.port < 0 || o.port > 65535)
    throw std::invalid_argument("--port must be in [0, 65535], got " + std::to_string(o.port));
  if (!is_loopback(o.host) && o.token.empty())
    throw std::invalid_argument("--host " + o.host +
                                " is not a loopback address: binding it requires --token");
  if (o.max_jobs < 1) throw std::invalid_argument("--max-jobs must be >= 1");
  if (o.max_streams < 1) throw std::invalid_argument("--max-streams must be >= 1");
  if (!(o.grace_s >= 0)) throw std::invalid_argument("--grace must be >= 0");
  if (!(o.heartbeat_s > 0)) throw std::invalid_argument("heartbeat interval must be > 0");
  if (o.public_read && o.token.empty())
    throw std::invalid_argument("--public-read only makes sense with --token");
  if (!(o.job_limits.wall_s >= 0)) throw std::invalid_argument("--job-wall must be >= 0");
  for (const auto& p : o.allow_paths) {
    std::error_code ec;
    if (p.empty() || !std::filesystem::is_directory(p, ec))
      throw std::invalid_argument("--allow-path " + p.string() + " is not a directory");
  }
}

api::App::App(const ServerOptions& o)
    : options(o),
      store(o.data_dir),
      hub(o.max_streams),
      scheduler(store,
                {o.executable, o.max_jobs, o.grace_s, std::chrono::milliseconds(100),
                 o.job_limits},
                [this] { hub.notify(); }),
      security({o.host, o.port, o.token, o.public_read,
                std::set<std::string>(o.allow_hosts.begin(), o.allow_hosts.end())}),
      paths([&o] {
        std::vector<std::filesystem::path> roots = {o.data_dir, o.configs_dir, o.models_dir};
        roots.insert(roots.end(), o.allow_paths.begin(), o.allow_paths.end());
        return roots;
      }()) {}

struct HttpServer::Impl {
  int lock_fd = -1;
  std::unique_ptr<api::App> app;
  httplib::Server server;
  int port = -1;
  bool started = false;
  ~Impl() {
    if (lock_fd >= 0) ::close(lock_fd);
  }
};

HttpServer::HttpServer(ServerOptions options) : impl_(std::make_unique<Impl>()) {
  check_server_options(options);
  if (options.executable.empty()) options.executable = self_executable();
  impl_->lock_fd = lock_data_dir(options.data_dir);
  impl_->app = std::make_unique<api::App>(options);
  auto& s = impl_->server;
  api::App& app = *impl_->app;
  s.set_payload_max_length(options.max_body_bytes);
  s.set_read_timeout(10, 0);
  s.set_write_timeout(10, 0);
  s.set_keep_alive_max_count(100);
  s.set_keep_alive_timeout(5);
  s.set_tcp_nodelay(true);  // headers and body go out in separate writes: no Nagle delay
  const int workers = options.max_streams + kRestWorkers;
  s.new_task_queue = [workers] { return new httplib::ThreadPool(workers); };
  s.set_default_headers({{"X-Content-Type-Options", "nosniff"},
                         {"X-Frame-Options", "DENY"},
                         {"Referrer-Policy", "no-referrer"}});
  s.set_pre_routing_handler(
      [&app](const httplib::Request& req, httplib::Response& res) { return gate(app, req, res); });
  register_routes(s, app);
  // Fills httplib's own errors (400 request line, 413, 414, ...) with a problem body. Handled
  // makes httplib set Content-Length; the ranges are dropped so an error stays one document.
  s.set_error_handler(
      httplib::Server::HandlerWithResponse([](const httplib::Request& req, httplib::Response& res) {
        if (res.body.empty())
          api::send_problem(res, res.status,
                            res.status == 413
                                ? "request body larger than the server accepts"
                                : "cannot serve " + req.method + " " + req.path.substr(0, 200));
        no_ranges(req);
        return httplib::Server::HandlerResponse::Handled;
      }));
  s.set_exception_handler(
      [](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
        api::map_exception(ep, res);
        no_ranges(req);
      });
}

HttpServer::~HttpServer() {
  stop();
  if (impl_->app) impl_->app->scheduler.stop();
}

int HttpServer::bind() {
  auto& o = impl_->app->options;
  int port = o.port;
  if (port == 0) {
    port = impl_->server.bind_to_any_port(o.host.c_str());
  } else if (!impl_->server.bind_to_port(o.host.c_str(), port)) {
    port = -1;
  }
  if (port < 0)
    throw std::runtime_error("cannot listen on " + o.host + ":" + std::to_string(o.port) +
                             " (address in use or not available)");
  impl_->port = port;
  impl_->app->security.set_port(port);
  return port;
}

void HttpServer::serve() {
  if (impl_->port < 0) bind();
  if (!impl_->started) {
    impl_->app->scheduler.start();  // re-attach or interrupt what a previous server left
    impl_->started = true;
  }
  impl_->server.listen_after_bind();
  impl_->app->scheduler.stop();  // job processes keep running; the next server re-attaches
}

void HttpServer::stop() {
  if (impl_) impl_->server.stop();
}

int HttpServer::port() const { return impl_->port; }

}  // namespace reorient
