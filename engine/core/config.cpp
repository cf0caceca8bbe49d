#include "engine/core/config.h"

#include <algorithm>
#include <cstdio>

namespace reorient {

using config::detail::format_number;

void Rule::check_number(double v, const std::string& path) const {
  if (gt_ && !(v > *gt_))
    throw ConfigError(path, "must be > " + format_number(*gt_) + ", got " + format_number(v));
  if (ge_ && !(v >= *ge_))
    throw ConfigError(path, "must be >= " + format_number(*ge_) + ", got " + format_number(v));
  if (lt_ && !(v < *lt_))
    throw ConfigError(path, "must be < " + format_number(*lt_) + ", got " + format_number(v));
  if (le_ && !(v <= *le_))
    throw ConfigError(path, "must be <= " + format_number(*le_) + ", got " + format_number(v));
}

void Rule::check_string(const std::string& s, const std::string& path) const {
  if (non_empty_ && s.empty()) throw ConfigError(path, "must not be empty");
  if (!choices_.empty() && std::find(choices_.begin(), choices_.end(), s) == choices_.end()) {
    throw ConfigError(path, "must be one of [" + join(choices_) + "], got \"" + s + "\"");
  }
}

void Rule::check_size(std::size_t n, const std::string& path) const {
  if (non_empty_ && n == 0) throw ConfigError(path, "must not be empty");
  if (min_size_ && max_size_ && *min_size_ == *max_size_ && n != *min_size_)
    throw ConfigError(path, "expected " + std::to_string(*min_size_) + " elements, got " +
                                std::to_string(n));
  if (min_size_ && n < *min_size_)
    throw ConfigError(path, "expected at least " + std::to_string(*min_size_) +
                                " elements, got " + std::to_string(n));
  if (max_size_ && n > *max_size_)
    throw ConfigError(path, "expected at most " + std::to_string(*max_size_) +
                                " elements, got " + std::to_string(n));
}

void Rule::describe_number(json* s) const {
  if (gt_) (*s)["exclusiveMinimum"] = *gt_;
  if (ge_) (*s)["minimum"] = *ge_;
  if (lt_) (*s)["exclusiveMaximum"] = *lt_;
  if (le_) (*s)["maximum"] = *le_;
}

void Rule::describe_string(json* s) const {
  if (!choices_.empty()) (*s)["enum"] = choices_;
  if (non_empty_) (*s)["minLength"] = 1;
  if (path_) (*s)["format"] = "path";
}

void Rule::describe_size(json* s) const {
  if (min_size_) (*s)["minItems"] = *min_size_;
  else if (non_empty_) (*s)["minItems"] = 1;
  if (max_size_) (*s)["maxItems"] = *max_size_;
}

namespace config {

namespace {
void collect_paths(const json& schema, const json& value, const std::string& path,
                   std::vector<PathField>* out) {
  if (value.is_null() || !schema.is_object()) return;
  const auto type = schema.find("type");
  if (type == schema.end()) return;
  if (*type == "object" && value.is_object()) {
    const auto props = schema.find("properties");
    if (props == schema.end()) return;
    for (const auto& [name, sub] : props->items())
      if (const auto it = value.find(name); it != value.end())
        collect_paths(sub, *it, path + "." + name, out);
  } else if (*type == "array" && value.is_array()) {
    const auto items = schema.find("items");
    if (items == schema.end()) return;
    for (std::size_t i = 0; i < value.size(); ++i)
      collect_paths(*items, value[i], path + "[" + std::to_string(i) + "]", out);
  } else if (*type == "string" && value.is_string() && schema.value("format", "") == "path") {
    if (!value.get<std::string>().empty()) out->push_back({path, value.get<std::string>()});
  }
}
}  // namespace

std::vector<PathField> path_fields(const json& schema, const json& config,
                                   const std::string& path) {
  std::vector<PathField> out;
  collect_paths(schema, config, path, &out);
  return out;
}

namespace detail {

std::string type_name(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return "boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned: return "integer " + j.dump();
    case json::value_t::number_float: return "number " + j.dump();
    case json::value_t::string: return "string " + j.dump();
    case json::value_t::array: return "array";
    case json::value_t::object: return "object";
    default: return "unsupported value";
  }
}

std::string format_number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

void Reader::finish() const {
  for (auto it = j_.begin(); it != j_.end(); ++it) {
    if (std::find(used_.begin(), used_.end(), it.key()) == used_.end()) {
      const ConfigError e(path_ + "." + it.key(), "unknown key (valid keys: " + join(used_) + ")");
      if (!collect(e)) throw e;
    }
  }
}

}  // namespace detail

void apply_override(json* doc, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("--set", "expected path=value, got \"" + assignment + "\"");
  const std::string path = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  json value = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (value.is_discarded()) value = text;  // a bare word is a string

  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const auto dot = path.find('.', start);
    parts.push_back(path.substr(start, dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  json* node = doc;
  std::string walked;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const std::string& key = parts[i];
    if (key.empty()) throw ConfigError("--set", "empty path segment in \"" + path + "\"");
    walked += (walked.empty() ? "" : ".") + key;
    const bool last = i + 1 == parts.size();
    if (node->is_array()) {
      std::size_t idx = 0;
      try {
        std::size_t used = 0;
        idx = std::stoul(key, &used);
        if (used != key.size()) throw std::invalid_argument("");
      } catch (...) {
        throw ConfigError(walked, "is an array index, expected a number, got \"" + key + "\"");
      }
      if (idx >= node->size())
        throw ConfigError(walked, "index out of range (array has " +
                                      std::to_string(node->size()) + " elements)");
      node = &(*node)[idx];
    } else {
      if (node->is_null()) *node = json::object();
      if (!node->is_object())
        throw ConfigError(walked, "cannot set a field inside a " + detail::type_name(*node));
      node = &(*node)[key];
    }
    if (last) *node = value;
  }
}

}  // namespace config
}  // namespace reorient
