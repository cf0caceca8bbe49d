// Checks on untrusted request input: JSON bodies (nesting depth and object width are bounded
// before nlohmann parses them, so hostile documents cannot exhaust the stack or go quadratic in
// ordered_json's key lookup), paths inside a directory, and numeric parameters.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "engine/core/config.h"

namespace reorient::api {

struct JsonLimits {
  int max_depth = 64;
  std::size_t max_object_keys = 1000;
};

/// Parses a request body; throws ApiError 400 naming the problem (malformed, too deep, too wide,
/// empty).
json parse_json_body(std::string_view body, const JsonLimits& limits = JsonLimits());

/// The file `relative` inside `base` (both resolved with symlinks): nullopt when it is absolute,
/// contains "." / ".." / empty segments or a NUL, or resolves outside `base`.
std::optional<std::filesystem::path> resolve_inside(const std::filesystem::path& base,
                                                    const std::string& relative);

/// A decimal id in [1, 2^53): throws ApiError 400 naming `what` otherwise.
std::int64_t parse_id(const std::string& s, const char* what);

/// An integer query parameter in [min, max]; throws ApiError 400 naming `name` otherwise.
std::int64_t parse_int_param(const std::string& s, const char* name, std::int64_t min,
                             std::int64_t max);

/// FNV-1a 64 of the canonical form (sorted keys, no whitespace) of a JSON document, as hex.
std::string canonical_hash(const json& doc);

}  // namespace reorient::api
