#include "server/auth.h"

#include <algorithm>
#include <cctype>

#include "server/problem.h"

namespace reorient::api {
namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// "name", "name:port", "[v6]" or "[v6]:port" -> (name without brackets, port or -1). The port
// is -2 when it is present but not a number.
std::pair<std::string, int> split_host_port(const std::string& hp) {
  std::string host = hp, port;
  if (!hp.empty() && hp[0] == '[') {
    const auto close = hp.find(']');
    if (close == std::string::npos) return {"", -2};
    host = hp.substr(1, close - 1);
    if (close + 1 < hp.size()) {
      if (hp[close + 1] != ':') return {"", -2};
      port = hp.substr(close + 2);
    }
  } else if (const auto colon = hp.rfind(':'); colon != std::string::npos) {
    host = hp.substr(0, colon);
    port = hp.substr(colon + 1);
    if (host.find(':') != std::string::npos) return {"", -2};  // unbracketed IPv6
  }
  if (port.empty()) return {lower(host), -1};
  if (port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos) return {"", -2};
  return {lower(host), std::stoi(port)};
}

bool is_wildcard(const std::string& h) { return h == "0.0.0.0" || h == "::" || h == "[::]"; }

}  // namespace

Security::Security(SecurityOptions options) : options_(std::move(options)) {
  hosts_ = {"localhost", "127.0.0.1", "::1"};
  const std::string bound = lower(options_.bind_host);
  if (!is_wildcard(bound)) hosts_.insert(bound);
  for (const auto& h : options_.extra_hosts) hosts_.insert(lower(h));
  check_host_ = !is_wildcard(bound) || !options_.extra_hosts.empty();
}

bool Security::host_header_ok(const std::string& header) const {
  const auto [host, port] = split_host_port(header);
  if (port == -2 || host.empty()) return false;
  if (!hosts_.count(host)) return false;
  return port == options_.port || (port == -1 && options_.port == 80);
}

bool Security::origin_ok(const std::string& origin) const {
  std::string rest;
  int default_port;
  if (origin.rfind("http://", 0) == 0) {
    rest = origin.substr(7);
    default_port = 80;
  } else if (origin.rfind("https://", 0) == 0) {
    rest = origin.substr(8);
    default_port = 443;
  } else {
    return false;  // "null", file://, chrome-extension://, ...
  }
  if (rest.find('/') != std::string::npos) return false;
  auto [host, port] = split_host_port(rest);
  if (port == -2 || host.empty()) return false;
  if (port == -1) port = default_port;
  if (check_host_ && !hosts_.count(host)) return false;
  return port == options_.port;
}

bool same_secret(const std::string& presented, const std::string& expected) {
  const std::string& t = expected;
  unsigned diff = presented.size() == t.size() ? 0u : 1u;
  for (std::size_t i = 0; i < presented.size(); ++i)
    diff |= static_cast<unsigned char>(presented[i]) ^
            static_cast<unsigned char>(t.empty() ? 0 : t[i % t.size()]);
  return diff == 0;
}

bool Security::token_ok(const std::string& presented) const {
  return same_secret(presented, options_.token);
}

void Security::check(const httplib::Request& req, Access access) const {
  if (check_host_) {
    if (!req.has_header("Host")) throw ApiError(400, "missing Host header");
    const std::string host = req.get_header_value("Host");
    if (!host_header_ok(host))
      throw ApiError(403, "Host \"" + host.substr(0, 100) +
                              "\" is not this server (allowed: localhost, 127.0.0.1, [::1], "
                              "the bound host and --allow-host names, with port " +
                              std::to_string(options_.port) + ")");
  }
  const bool mutating = req.method != "GET" && req.method != "HEAD" && req.method != "OPTIONS";
  if (mutating && req.has_header("Origin")) {
    const std::string origin = req.get_header_value("Origin");
    if (!origin_ok(origin))
      throw ApiError(403, "cross-origin request from \"" + origin.substr(0, 100) + "\" refused");
  }
  if (options_.token.empty() || access == Access::kPublic) return;
  if (access == Access::kRead && options_.public_read) return;
  std::string presented;
  bool have = false;
  if (req.has_header("Authorization")) {
    const std::string auth = req.get_header_value("Authorization");
    if (auth.size() < 7 || lower(auth.substr(0, 7)) != "bearer ")
      throw ApiError(401, "Authorization must be \"Bearer <token>\"")
          .header("WWW-Authenticate", "Bearer realm=\"reorient\"");
    presented = auth.substr(7);
    have = true;
  } else if ((req.method == "GET" || req.method == "HEAD") && req.has_param("access_token")) {
    presented = req.get_param_value("access_token");
    have = true;
  }
  if (!have)
    throw ApiError(401, "this request needs the server's token (Authorization: Bearer <token>)")
        .header("WWW-Authenticate", "Bearer realm=\"reorient\"");
  if (!token_ok(presented))
    throw ApiError(403, "wrong token")
        .header("WWW-Authenticate", "Bearer realm=\"reorient\", error=\"invalid_token\"");
}

}  // namespace reorient::api
