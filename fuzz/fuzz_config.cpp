// Fuzz target: the typed-config path of a job spec (engine/core/config.h): JSON text ->
// nlohmann -> config::parse with validation, on a struct with every supported field type and on
// the PPO config (nested structs, enums, cross-field checks). Anything but a ConfigError (or
// a JSON parse error) is a bug; a config that parses must write and re-parse to itself.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/learn/ppo_config.h"

namespace {

using namespace reorient;

enum class Kind { kA, kB };
REORIENT_ENUM_NAMES(Kind, {Kind::kA, "a"}, {Kind::kB, "b"})

struct Inner {
  double x = 0.5;
  std::vector<int> sizes = {1, 2};
  template <class V>
  void visit(V& v) {
    v("x", x, "", Rule().ge(0).le(1));
    v("sizes", sizes, "", Rule().gt(0).max_size(8));
  }
  void validate(const std::string& path) const {
    if (sizes.size() > 4 && x > 0.9) throw ConfigError(path + ".x", "too big for many sizes");
  }
};

struct Everything {
  bool flag = false;
  int count = 3;
  std::uint64_t seed = 0;
  float scale = 1;
  std::string name = "n";
  std::string file;
  Kind kind = Kind::kA;
  std::optional<double> maybe;
  std::array<double, 4> q = {1, 0, 0, 0};
  std::vector<Kind> kinds;
  Inner inner;
  std::vector<Inner> stages = {Inner{}};
  template <class V>
  void visit(V& v) {
    v("flag", flag);
    v("count", count, "", Rule().ge(1).lt(1000));
    v("seed", seed);
    v("scale", scale, "", Rule().gt(0));
    v("name", name, "", Rule().one_of({"n", "m"}));
    v("file", file, "", Rule().path());
    v("kind", kind);
    v("maybe", maybe);
    v("q", q);
    v("kinds", kinds);
    v("inner", inner);
    v("stages", stages, "", Rule().max_size(4));
  }
};

template <class C>
void round_trip(const json& doc) {
  C c;
  try {
    c = config::parse<C>(doc);
  } catch (const ConfigError& e) {
    if (e.problems().empty() || std::string(e.what()).empty()) __builtin_trap();
    return;
  }
  const json out = config::to_json(c);
  if (config::to_json(config::parse<C>(out)) != out) __builtin_trap();
  (void)config::path_fields(config::schema<C>(), out);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const json doc = json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return 0;
  round_trip<Everything>(doc);
  round_trip<learn::PpoConfig>(doc);
  // An override applied to the document, as `--set` does.
  if (doc.is_object() && doc.contains("set") && doc["set"].is_string()) {
    json copy = doc;
    try {
      config::apply_override(&copy, doc["set"].get<std::string>());
    } catch (const ConfigError&) {
    }
  }
  return 0;
}
