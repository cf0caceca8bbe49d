#include "server/request_guard.h"

#include <cctype>
#include <cstdio>
#include <system_error>
#include <vector>

#include "server/problem.h"

namespace reorient::api {
namespace {

// One pass over the text outside strings: bracket depth and keys per object. It does not
// validate JSON (nlohmann does); it only bounds the work the parser and the config code do.
void check_shape(std::string_view s, const JsonLimits& limits) {
  struct Level {
    bool object;
    std::size_t keys;
  };
  std::vector<Level> stack;
  bool in_string = false, escaped = false;
  for (char c : s) {
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
      continue;
    }
    switch (c) {
      case '"':
        in_string = true;
        break;
      case '{':
      case '[':
        if (static_cast<int>(stack.size()) >= limits.max_depth)
          throw ApiError(400,
                         "JSON nested deeper than " + std::to_string(limits.max_depth) + " levels");
        stack.push_back({c == '{', 0});
        break;
      case '}':
      case ']':
        if (!stack.empty()) stack.pop_back();
        break;
      case ':':
        if (!stack.empty() && stack.back().object && ++stack.back().keys > limits.max_object_keys)
          throw ApiError(400, "JSON object with more than " +
                                  std::to_string(limits.max_object_keys) + " keys");
        break;
      default:
        break;
    }
  }
}

}  // namespace

json parse_json_body(std::string_view body, const JsonLimits& limits) {
  std::size_t first = 0;
  while (first < body.size() && std::isspace(static_cast<unsigned char>(body[first]))) ++first;
  if (first == body.size()) throw ApiError(400, "empty request body; expected a JSON document");
  check_shape(body, limits);
  try {
    return json::parse(body.begin(), body.end());
  } catch (const json::parse_error& e) {
    throw ApiError(400, std::string("malformed JSON: ") + e.what());
  }
}

std::optional<std::filesystem::path> resolve_inside(const std::filesystem::path& base,
                                                    const std::string& relative) {
  namespace fs = std::filesystem;
  if (relative.empty() || relative.size() > 4096 || relative[0] == '/' ||
      relative.find('\0') != std::string::npos || relative.find('\\') != std::string::npos)
    return std::nullopt;
  std::size_t start = 0;
  while (start <= relative.size()) {
    auto end = relative.find('/', start);
    if (end == std::string::npos) end = relative.size();
    const std::string part = relative.substr(start, end - start);
    if (part.empty() || part == "." || part == "..") return std::nullopt;
    start = end + 1;
  }
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(base, ec);
  if (ec) return std::nullopt;
  const fs::path target = fs::weakly_canonical(root / relative, ec);
  if (ec) return std::nullopt;
  // Component-wise prefix check (a plain string prefix would accept "artifacts2/...").
  auto r = root.begin(), t = target.begin();
  for (; r != root.end(); ++r, ++t)
    if (t == target.end() || *r != *t) return std::nullopt;
  if (t == target.end()) return std::nullopt;  // the base itself
  return target;
}

std::int64_t parse_id(const std::string& s, const char* what) {
  const bool digits =
      !s.empty() && s.size() <= 15 && s.find_first_not_of("0123456789") == std::string::npos;
  if (!digits || s[0] == '0')
    throw ApiError(400, std::string(what) + " must be a positive decimal integer, got \"" +
                            s.substr(0, 40) + "\"");
  return std::stoll(s);
}

std::int64_t parse_int_param(const std::string& s, const char* name, std::int64_t min,
                             std::int64_t max) {
  std::size_t i = (!s.empty() && s[0] == '-') ? 1 : 0;
  const bool ok = s.size() > i && s.size() - i <= 18 &&
                  s.find_first_not_of("0123456789", i) == std::string::npos;
  if (!ok)
    throw ApiError(400,
                   std::string("query parameter ") + name + " must be an integer, got \"" +
                       s.substr(0, 40) + "\"",
                   name);
  const std::int64_t v = std::stoll(s);
  if (v < min || v > max)
    throw ApiError(400,
                   std::string("query parameter ") + name + " must be in [" + std::to_string(min) +
                       ", " + std::to_string(max) + "], got " + s,
                   name);
  return v;
}

std::string canonical_hash(const json& doc) {
  const std::string canon = nlohmann::json::parse(doc.dump()).dump();
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : canon) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return std::string(buf) + ":" + std::to_string(canon.size());
}

}  // namespace reorient::api
