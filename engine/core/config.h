// Typed configuration: plain structs with defaults in the struct and one `visit` that lists the
// fields. The same visit drives JSON reading (with validation and field paths), JSON writing and
// the JSON schema that `reorient kinds` and the dashboard show.
//
// Example:
//   struct OptimizerConfig {
//     double lr = 1e-3;
//     int warmup_epochs = 2;
//     template <class V> void visit(V& v) {
//       v("lr", lr, "Adam learning rate", Rule().gt(0));
//       v("warmup_epochs", warmup_epochs, "linear warm-up epochs", Rule().ge(0));
//     }
//     // Optional cross-field checks; throw ConfigError(path + ".field", "...").
//     void validate(const std::string& path) const;
//   };
//   auto cfg = config::parse<OptimizerConfig>(json, "config.optimizer");  // throws ConfigError
//
// Supported field types: bool, integers, float/double, std::string, std::vector<T>,
// std::array<T, N>, std::optional<T> (JSON null or absent = empty), nested config structs, and
// enums declared with REORIENT_ENUM_NAMES (below). Unknown keys, wrong types and out-of-range
// values are errors naming the field path.
//
// A field that is one of a fixed set of names is an enum whose names are declared once, next to
// it; reading, writing, the schema's "enum" list and the error message all come from that list:
//   enum class Activation { kElu, kRelu, kTanh };
//   REORIENT_ENUM_NAMES(Activation, {Activation::kElu, "elu"}, {Activation::kRelu, "relu"},
//                       {Activation::kTanh, "tanh"})
//   ...  v("activation", activation, "hidden activation");   // JSON: "elu" | "relu" | "tanh"
// The macro defines enum_names(E) in the enum's namespace (found by argument-dependent lookup);
// enum_name(e) and parse_enum<E>(s) convert outside configs.
#pragma once

#include <array>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "engine/core/error.h"
#include "engine/core/strings.h"

namespace reorient {

using json = nlohmann::ordered_json;

/// Constraints of one field. Numeric bounds and `one_of` apply to a number or string and to the
/// elements of an array; size bounds apply to arrays.
class Rule {
 public:
  Rule& gt(double v) { gt_ = v; return *this; }
  Rule& ge(double v) { ge_ = v; return *this; }
  Rule& lt(double v) { lt_ = v; return *this; }
  Rule& le(double v) { le_ = v; return *this; }
  Rule& one_of(std::vector<std::string> choices) { choices_ = std::move(choices); return *this; }
  Rule& size(std::size_t n) { min_size_ = max_size_ = n; return *this; }
  Rule& min_size(std::size_t n) { min_size_ = n; return *this; }
  Rule& max_size(std::size_t n) { max_size_ = n; return *this; }
  Rule& non_empty() { non_empty_ = true; return *this; }
  /// The string names a file or folder that the job opens: the schema says "format": "path",
  /// and a server confines such fields to its allowed roots (config::path_fields finds them).
  Rule& path() { path_ = true; return *this; }
  bool is_path() const { return path_; }

  /// Throws ConfigError(path, ...) if v violates a numeric bound.
  void check_number(double v, const std::string& path) const;
  void check_string(const std::string& s, const std::string& path) const;
  void check_size(std::size_t n, const std::string& path) const;
  /// Adds the constraints to a JSON-schema object (for a number, a string or an array).
  void describe_number(json* schema) const;
  void describe_string(json* schema) const;
  void describe_size(json* schema) const;

 private:
  std::optional<double> gt_, ge_, lt_, le_;
  std::vector<std::string> choices_;
  std::optional<std::size_t> min_size_, max_size_;
  bool non_empty_ = false;
  bool path_ = false;
};

/// The (value, name) list of an enum, in declaration order (what REORIENT_ENUM_NAMES defines).
template <class E>
using EnumNameList = std::vector<std::pair<E, const char*>>;

#define REORIENT_ENUM_NAMES(E, ...)                                   \
  inline const ::reorient::EnumNameList<E>& enum_names(E) {           \
    static const ::reorient::EnumNameList<E> names{__VA_ARGS__};      \
    return names;                                                     \
  }

namespace config::detail {
template <class T, class = void>
struct has_enum_names : std::false_type {};
template <class T>
struct has_enum_names<T, std::void_t<decltype(enum_names(std::declval<T>()))>>
    : std::is_enum<T> {};
}  // namespace config::detail

/// The names of E, in declaration order.
template <class E>
std::vector<std::string> enum_name_list() {
  std::vector<std::string> out;
  for (const auto& [value, name] : enum_names(E{})) out.emplace_back(name);
  return out;
}

/// "a, b, c": the names of E for messages.
template <class E>
std::string enum_name_join() {
  return join(enum_name_list<E>());
}

/// The name of `e`; "<invalid E>" for a value outside the list (a cast gone wrong).
template <class E, class = std::enable_if_t<config::detail::has_enum_names<E>::value>>
const char* enum_name(E e) {
  for (const auto& [value, name] : enum_names(e))
    if (value == e) return name;
  return "<invalid enum value>";
}

/// The value named `s`, or nothing.
template <class E>
std::optional<E> find_enum(const std::string& s) {
  for (const auto& [value, name] : enum_names(E{}))
    if (s == name) return value;
  return std::nullopt;
}

/// The value named `s`; throws ConfigError(path, "must be one of [...], got \"s\"") otherwise.
template <class E>
E parse_enum(const std::string& s, const std::string& path) {
  if (auto v = find_enum<E>(s)) return *v;
  throw ConfigError(path, "must be one of [" + enum_name_join<E>() + "], got \"" + s + "\"");
}

namespace config {
namespace detail {

template <class T, class = void>
struct is_config : std::false_type {};
template <class T>
struct is_config<T, std::void_t<decltype(std::declval<T&>().visit(std::declval<int&>()))>>
    : std::true_type {};
// visit is a template, so probing with int& is enough to detect its presence.

template <class T, class = void>
struct has_validate : std::false_type {};
template <class T>
struct has_validate<T, std::void_t<decltype(std::declval<const T&>().validate(std::string()))>>
    : std::true_type {};

template <class T>
struct is_vector : std::false_type {};
template <class T, class A>
struct is_vector<std::vector<T, A>> : std::true_type {};
template <class T>
struct is_std_array : std::false_type {};
template <class T, std::size_t N>
struct is_std_array<std::array<T, N>> : std::true_type {};
template <class T>
struct is_optional : std::false_type {};
template <class T>
struct is_optional<std::optional<T>> : std::true_type {};

std::string type_name(const json& j);
std::string format_number(double v);

class Reader;
class Writer;
class Schema;

template <class T>
void read_value(const json& j, T& out, const std::string& path, const Rule& rule);
template <class T>
json write_value(const T& v);
template <class T>
json schema_value(const T& v, const char* doc, const Rule& rule);

/// Where the Readers of one config::parse put the problems they find, so that a config with
/// several is answered with all of them (null outside parse: the first one throws).
inline std::vector<ConfigError::Problem>*& error_sink() {
  thread_local std::vector<ConfigError::Problem>* sink = nullptr;
  return sink;
}
/// Sets the sink for a scope (null: throw at once) and restores the previous one.
class SinkScope {
 public:
  explicit SinkScope(std::vector<ConfigError::Problem>* sink) : saved_(error_sink()) {
    error_sink() = sink;
  }
  ~SinkScope() { error_sink() = saved_; }
  SinkScope(const SinkScope&) = delete;
  SinkScope& operator=(const SinkScope&) = delete;

 private:
  std::vector<ConfigError::Problem>* saved_;
};
/// Records `e` in the sink; false when there is none (the caller rethrows).
inline bool collect(const ConfigError& e) {
  auto* sink = error_sink();
  if (!sink) return false;
  sink->insert(sink->end(), e.problems().begin(), e.problems().end());
  return true;
}
inline std::size_t problems_so_far() { return error_sink() ? error_sink()->size() : 0; }

/// Reads the fields of one JSON object into a struct, tracking which keys were used. A field
/// that fails is recorded (error_sink) and the next field is read.
class Reader {
 public:
  Reader(const json& j, std::string path) : j_(j), path_(std::move(path)) {}
  template <class T>
  void operator()(const char* name, T& value, const char* doc = "", const Rule& rule = Rule()) {
    (void)doc;
    used_.push_back(name);
    try {
      auto it = j_.find(name);
      if (it == j_.end()) {
        // Keep the default, but a default that breaks its own rule marks a required field.
        try {
          SinkScope first_only(nullptr);
          T copy = value;
          read_value(write_value(value), copy, path_ + "." + name, rule);
        } catch (const ConfigError& e) {
          throw ConfigError(e.field(), "required (" + e.reason() + ")");
        }
        return;
      }
      read_value(*it, value, path_ + "." + name, rule);
    } catch (const ConfigError& e) {
      if (!collect(e)) throw;
    }
  }
  /// Throws for keys the struct does not have, listing the valid ones.
  void finish() const;

 private:
  const json& j_;
  std::string path_;
  std::vector<std::string> used_;
};

class Writer {
 public:
  template <class T>
  void operator()(const char* name, T& value, const char* = "", const Rule& = Rule()) {
    out[name] = write_value(value);
  }
  json out = json::object();
};

class Schema {
 public:
  template <class T>
  void operator()(const char* name, T& value, const char* doc = "", const Rule& rule = Rule()) {
    props[name] = schema_value(value, doc, rule);
  }
  json props = json::object();
};

template <class T>
void read_value(const json& j, T& out, const std::string& path, const Rule& rule) {
  if constexpr (std::is_same_v<T, bool>) {
    if (!j.is_boolean()) throw ConfigError(path, "expected boolean, got " + type_name(j));
    out = j.get<bool>();
  } else if constexpr (std::is_integral_v<T>) {
    long double v;
    if (j.is_number_integer()) {
      v = j.is_number_unsigned() ? (long double)j.get<std::uint64_t>()
                                 : (long double)j.get<std::int64_t>();
    } else if (j.is_number_float() && std::isfinite(j.get<double>()) &&
               std::floor(j.get<double>()) == j.get<double>()) {
      v = j.get<double>();
    } else {
      throw ConfigError(path, "expected integer, got " + type_name(j));
    }
    if (v < (long double)std::numeric_limits<T>::min() ||
        v > (long double)std::numeric_limits<T>::max())
      throw ConfigError(path, "integer out of range, got " + j.dump());
    rule.check_number((double)v, path);
    out = static_cast<T>(v);
  } else if constexpr (std::is_floating_point_v<T>) {
    if (!j.is_number()) throw ConfigError(path, "expected number, got " + type_name(j));
    const double v = j.get<double>();
    if (!std::isfinite(v)) throw ConfigError(path, "must be finite");
    rule.check_number(v, path);
    out = static_cast<T>(v);
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!j.is_string()) throw ConfigError(path, "expected string, got " + type_name(j));
    out = j.get<std::string>();
    rule.check_string(out, path);
  } else if constexpr (has_enum_names<T>::value) {
    if (!j.is_string()) throw ConfigError(path, "expected string, got " + type_name(j));
    out = parse_enum<T>(j.get<std::string>(), path);
  } else if constexpr (is_optional<T>::value) {
    if (j.is_null()) {
      out.reset();
    } else {
      typename T::value_type v{};
      if (out) v = *out;
      read_value(j, v, path, rule);
      out = std::move(v);
    }
  } else if constexpr (is_vector<T>::value) {
    if (!j.is_array()) throw ConfigError(path, "expected array, got " + type_name(j));
    rule.check_size(j.size(), path);
    T v(j.size());
    for (std::size_t i = 0; i < j.size(); ++i)
      read_value(j[i], v[i], path + "[" + std::to_string(i) + "]", rule);
    out = std::move(v);
  } else if constexpr (is_std_array<T>::value) {
    if (!j.is_array()) throw ConfigError(path, "expected array, got " + type_name(j));
    if (j.size() != std::tuple_size<T>::value)
      throw ConfigError(path, "expected " + std::to_string(std::tuple_size<T>::value) +
                                  " elements, got " + std::to_string(j.size()));
    for (std::size_t i = 0; i < j.size(); ++i)
      read_value(j[i], out[i], path + "[" + std::to_string(i) + "]", rule);
  } else if constexpr (is_config<T>::value) {
    if (!j.is_object()) throw ConfigError(path, "expected object, got " + type_name(j));
    Reader r(j, path);
    const std::size_t before = problems_so_far();
    out.visit(r);
    r.finish();
    // Cross-field checks only on a struct whose fields all read.
    if constexpr (has_validate<T>::value) {
      if (problems_so_far() == before) {
        try {
          out.validate(path);
        } catch (const ConfigError& e) {
          if (!collect(e)) throw;
        }
      }
    }
  } else {
    static_assert(sizeof(T) == 0, "unsupported config field type");
  }
}

template <class T>
json write_value(const T& v) {
  if constexpr (std::is_same_v<T, bool> || std::is_arithmetic_v<T> ||
                std::is_same_v<T, std::string>) {
    return json(v);
  } else if constexpr (has_enum_names<T>::value) {
    return json(enum_name(v));
  } else if constexpr (is_optional<T>::value) {
    return v ? write_value(*v) : json(nullptr);
  } else if constexpr (is_vector<T>::value || is_std_array<T>::value) {
    json a = json::array();
    for (const auto& e : v) a.push_back(write_value(e));
    return a;
  } else if constexpr (is_config<T>::value) {
    Writer w;
    const_cast<T&>(v).visit(w);
    return w.out;
  } else {
    static_assert(sizeof(T) == 0, "unsupported config field type");
  }
}

template <class T>
json schema_value(const T& v, const char* doc, const Rule& rule) {
  json s = json::object();
  if constexpr (std::is_same_v<T, bool>) {
    s["type"] = "boolean";
  } else if constexpr (std::is_integral_v<T>) {
    s["type"] = "integer";
    rule.describe_number(&s);
  } else if constexpr (std::is_floating_point_v<T>) {
    s["type"] = "number";
    rule.describe_number(&s);
  } else if constexpr (std::is_same_v<T, std::string>) {
    s["type"] = "string";
    rule.describe_string(&s);
  } else if constexpr (has_enum_names<T>::value) {
    s["type"] = "string";
    s["enum"] = enum_name_list<T>();
  } else if constexpr (is_optional<T>::value) {
    typename T::value_type inner{};
    if (v) inner = *v;
    s = schema_value(inner, doc, rule);
    s["nullable"] = true;
  } else if constexpr (is_vector<T>::value || is_std_array<T>::value) {
    s["type"] = "array";
    typename T::value_type elem{};
    json items = schema_value(elem, "", rule);
    items.erase("default");
    items.erase("description");
    s["items"] = items;
    if constexpr (is_std_array<T>::value) {
      s["minItems"] = std::tuple_size<T>::value;
      s["maxItems"] = std::tuple_size<T>::value;
    } else {
      rule.describe_size(&s);
    }
  } else if constexpr (is_config<T>::value) {
    Schema sc;
    const_cast<T&>(v).visit(sc);
    s["type"] = "object";
    s["additionalProperties"] = false;
    s["properties"] = sc.props;
  }
  if (doc && *doc) s["description"] = doc;
  if constexpr (!is_config<T>::value) s["default"] = write_value(v);
  return s;
}

}  // namespace detail

/// Parse and validate a config struct from JSON. `path` prefixes every error's field path.
/// Throws one ConfigError with every problem found (unknown keys, wrong types, broken rules,
/// and the cross-field checks of the structs whose fields read).
template <class C>
C parse(const json& j, const std::string& path = "config") {
  C c{};
  std::vector<ConfigError::Problem> problems;
  {
    detail::SinkScope scope(&problems);
    detail::read_value(j, c, path, Rule());
  }
  if (!problems.empty()) throw ConfigError(std::move(problems));
  return c;
}

/// The struct as JSON (every field, defaults included).
template <class C>
json to_json(const C& c) {
  return detail::write_value(c);
}

/// JSON schema of C with the defaults of a default-constructed C.
template <class C>
json schema() {
  C c{};
  return detail::schema_value(c, "", Rule());
}

/// A field of a config that names a file (declared with Rule().path()) and its value.
struct PathField {
  std::string field;  ///< "config.encoder.checkpoint", "config.mesh_paths[1]"
  std::string value;
};

/// Every non-empty path-valued field of `config` (a resolved config of the struct `schema`
/// describes), found through the schema's "format": "path" marks, in field order.
std::vector<PathField> path_fields(const json& schema, const json& config,
                                   const std::string& path = "config");

/// Apply one `--set` override "a.b.c=value" to `doc` (the value is parsed as JSON when it is
/// valid JSON, otherwise taken as a string). Numeric path segments index arrays. Throws
/// ConfigError for a malformed override.
void apply_override(json* doc, const std::string& assignment);

}  // namespace config
}  // namespace reorient
