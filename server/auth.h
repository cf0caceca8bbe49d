// Who may talk to the server.
//  * Host check (every request): Host must name the server: localhost, 127.0.0.1, [::1], the bound
//    host or an --allow-host name, with the bound port. Stops DNS rebinding. Skipped when bound to
//    a wildcard address (0.0.0.0 / ::) without --allow-host, where the token is the guard.
//  * Origin check (mutating requests): a browser Origin must be http(s)://<allowed host>:<port>.
//  * Token: with --token, every mutating request needs `Authorization: Bearer <token>`, and so do
//    read-only API requests unless --public-read. GET requests may pass it as ?access_token=
//    (EventSource cannot set headers). /api/health and the dashboard files are public.
#pragma once

#include <httplib.h>

#include <set>
#include <string>

namespace reorient::api {

enum class Access { kPublic, kRead, kWrite };

/// Whether `presented` equals `expected`, in time that depends only on `presented`'s length (no
/// early exit on the first differing byte). An empty `expected` matches nothing but "".
bool same_secret(const std::string& presented, const std::string& expected);

struct SecurityOptions {
  std::string bind_host = "127.0.0.1";
  int port = 0;
  std::string token;
  bool public_read = false;
  std::set<std::string> extra_hosts;  ///< --allow-host
};

class Security {
 public:
  explicit Security(SecurityOptions options);
  /// The bound port (known only after bind()).
  void set_port(int port) { options_.port = port; }
  /// Throws ApiError (400 / 401 / 403) when the request must not go on.
  void check(const httplib::Request& req, Access access) const;

 private:
  bool host_header_ok(const std::string& header) const;
  bool origin_ok(const std::string& origin) const;
  bool token_ok(const std::string& presented) const;

  SecurityOptions options_;
  std::set<std::string> hosts_;
  bool check_host_ = true;
};

}  // namespace reorient::api
