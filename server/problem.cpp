#include "server/problem.h"

#include <cctype>
#include <cstdio>

#include "engine/core/config.h"
#include "server/store.h"

namespace reorient::api {

const char* status_title(int status) {
  switch (status) {
    case 400:
      return "Bad Request";
    case 401:
      return "Unauthorized";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 406:
      return "Not Acceptable";
    case 409:
      return "Conflict";
    case 411:
      return "Length Required";
    case 413:
      return "Payload Too Large";
    case 414:
      return "URI Too Long";
    case 415:
      return "Unsupported Media Type";
    case 416:
      return "Range Not Satisfiable";
    case 422:
      return "Unprocessable Content";
    case 429:
      return "Too Many Requests";
    case 431:
      return "Request Header Fields Too Large";
    case 500:
      return "Internal Server Error";
    case 503:
      return "Service Unavailable";
    default:
      return status >= 500 ? "Server Error" : "Client Error";
  }
}

void send_problem(httplib::Response& res, int status, const std::string& detail,
                  const std::string& field, const json& errors) {
  std::string slug;
  for (const char* p = status_title(status); *p; ++p)
    slug += *p == ' ' ? '-' : static_cast<char>(std::tolower(static_cast<unsigned char>(*p)));
  json p = json::object();
  p["type"] = "urn:reorient:problem:" + slug;
  p["title"] = status_title(status);
  p["status"] = status;
  p["detail"] = detail;
  if (!field.empty()) p["field"] = field;
  if (errors.is_array()) p["errors"] = errors;
  res.status = status;
  // Invalid UTF-8 from a request (echoed in a detail) must not make dump() throw.
  res.set_content(p.dump(-1, ' ', false, json::error_handler_t::replace),
                  "application/problem+json");
}

void map_exception(std::exception_ptr ep, httplib::Response& res) {
  try {
    if (ep) std::rethrow_exception(ep);
    send_problem(res, 500, "unknown error");
  } catch (const ApiError& e) {
    for (const auto& [k, v] : e.headers()) res.set_header(k, v);
    send_problem(res, e.status(), e.what(), e.field());
  } catch (const ConfigError& e) {
    // Every problem of the spec, each with its field, so a client fixes them in one go.
    json errors = json::array();
    for (const auto& p : e.problems()) errors.push_back({{"field", p.field}, {"detail", p.reason}});
    send_problem(res, 422, e.what(), e.field(), errors);
  } catch (const store::IdempotencyConflict& e) {
    send_problem(res, 422, e.what(), "Idempotency-Key");
  } catch (const store::StoreBusy& e) {
    res.set_header("Retry-After", "1");
    send_problem(res, 503, e.what());
  } catch (const json::exception& e) {
    send_problem(res, 400, e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reorient: internal error: %s\n", e.what());
    send_problem(res, 500, e.what());
  } catch (...) {
    send_problem(res, 500, "unknown error");
  }
}

}  // namespace reorient::api
