// The route table of the HTTP API: method, path template (as in api/openapi.yaml), who may
// call it, and the handler. The server registers exactly these routes with httplib, the
// security gate and the 404/405 logic read the same table, and the OpenAPI test compares it
// with api/openapi.yaml.
#pragma once

#include <httplib.h>

#include <string>
#include <vector>

#include "server/auth.h"

namespace reorient::api {

struct App;
using Handler = void (*)(App& app, const httplib::Request& req, httplib::Response& res);

struct Route {
  const char* method;  ///< GET, POST, DELETE
  const char* path;    ///< OpenAPI template, e.g. /api/jobs/{id}/artifacts/{path}
  Access access;
  Handler handler;
};

/// Every route, in matching order.
const std::vector<Route>& routes();

/// The regular expression httplib matches for a path template ({path} spans segments, {file}
/// is one segment with an extension, other parameters are one segment).
std::string route_regex(const std::string& path_template);

/// The route serving (method, path); HEAD is served by GET routes. When none serves the method,
/// `allow` lists the methods that do serve the path ("" when no route knows the path).
const Route* match_route(const std::string& method, const std::string& path, std::string* allow);

}  // namespace reorient::api
