// Errors of the HTTP API as RFC 9457 problem details (application/problem+json):
//   {"type", "title", "status", "detail", "field"?}
// Handlers throw ApiError (or let ConfigError & co. escape); map_exception is the one place that
// turns any exception into a response.
#pragma once

#include <httplib.h>

#include <exception>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "engine/core/config.h"

namespace reorient::api {

class ApiError : public std::runtime_error {
 public:
  ApiError(int status, std::string detail, std::string field = "")
      : std::runtime_error(detail), status_(status), field_(std::move(field)) {}
  ApiError& header(std::string name, std::string value) {
    headers_.emplace_back(std::move(name), std::move(value));
    return *this;
  }
  int status() const { return status_; }
  const std::string& field() const { return field_; }
  const std::vector<std::pair<std::string, std::string>>& headers() const { return headers_; }

 private:
  int status_;
  std::string field_;
  std::vector<std::pair<std::string, std::string>> headers_;
};

/// The reason phrase used as the problem's title ("Not Found", ...).
const char* status_title(int status);

/// Writes a problem response; `errors` (an array of {field, detail}) lists every problem of
/// an invalid spec.
void send_problem(httplib::Response& res, int status, const std::string& detail,
                  const std::string& field = "", const json& errors = json());

/// Maps any exception to a problem response: ApiError as given, ConfigError 422 with its field,
/// a busy store 503, anything else 500. Never throws.
void map_exception(std::exception_ptr ep, httplib::Response& res);

}  // namespace reorient::api
