#include "engine/core/config.h"

#include <gtest/gtest.h>

namespace reorient {
namespace {

struct Optimizer {
  double lr = 1e-3;
  int warmup = 2;
  template <class V>
  void visit(V& v) {
    v("lr", lr, "learning rate", Rule().gt(0));
    v("warmup", warmup, "warm-up epochs", Rule().ge(0));
  }
};

struct Train {
  std::string object = "pear";
  bool shuffle = true;
  std::vector<double> radii = {0.15, 0.35};
  std::array<double, 4> q = {1, 0, 0, 0};
  std::optional<int> seed;
  Optimizer optimizer;
  std::vector<Optimizer> stages = {Optimizer{}};
  template <class V>
  void visit(V& v) {
    v("object", object, "object name", Rule().one_of({"pear", "peach"}));
    v("shuffle", shuffle);
    v("radii", radii, "radii", Rule().gt(0).min_size(1).max_size(4));
    v("q", q, "quaternion wxyz");
    v("seed", seed, "seed or null");
    v("optimizer", optimizer);
    v("stages", stages);
  }
  void validate(const std::string& path) const {
    if (optimizer.warmup > 100) throw ConfigError(path + ".optimizer.warmup", "too long");
  }
};

enum class Mode { kFast, kExact, kCareful };
REORIENT_ENUM_NAMES(Mode, {Mode::kFast, "fast"}, {Mode::kExact, "exact"},
                    {Mode::kCareful, "careful"})

struct WithEnums {
  Mode mode = Mode::kExact;
  std::vector<Mode> stages = {Mode::kFast};
  std::optional<Mode> fallback;
  template <class V>
  void visit(V& v) {
    v("mode", mode, "how");
    v("stages", stages, "per stage");
    v("fallback", fallback, "or null");
  }
};

std::string error_of(const char* text) {
  try {
    config::parse<Train>(json::parse(text));
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, DefaultsWhenEmpty) {
  const Train t = config::parse<Train>(json::object());
  EXPECT_EQ(t.object, "pear");
  EXPECT_DOUBLE_EQ(t.optimizer.lr, 1e-3);
  EXPECT_FALSE(t.seed.has_value());
}

TEST(Config, ReadsNestedValues) {
  const Train t = config::parse<Train>(json::parse(
      R"({"object":"peach","radii":[0.1],"seed":7,"optimizer":{"lr":0.5},"stages":[{"warmup":3},{}]})"));
  EXPECT_EQ(t.object, "peach");
  EXPECT_EQ(t.radii, std::vector<double>{0.1});
  EXPECT_EQ(*t.seed, 7);
  EXPECT_DOUBLE_EQ(t.optimizer.lr, 0.5);
  ASSERT_EQ(t.stages.size(), 2u);
  EXPECT_EQ(t.stages[0].warmup, 3);
  EXPECT_EQ(t.stages[1].warmup, 2);
}

TEST(Config, ErrorsNameTheFieldPath) {
  EXPECT_EQ(error_of(R"({"optimizer":{"lr":-1}})"), "config.optimizer.lr: must be > 0, got -1");
  EXPECT_EQ(error_of(R"({"optimizer":{"lr":"x"}})"),
            "config.optimizer.lr: expected number, got string \"x\"");
  EXPECT_EQ(error_of(R"({"optimizer":{"warmup":1.5}})"),
            "config.optimizer.warmup: expected integer, got number 1.5");
  EXPECT_EQ(error_of(R"({"object":"banana"})"),
            "config.object: must be one of [pear, peach], got \"banana\"");
  EXPECT_EQ(error_of(R"({"radii":[0.1,-2]})"), "config.radii[1]: must be > 0, got -2");
  EXPECT_EQ(error_of(R"({"radii":[]})"), "config.radii: expected at least 1 elements, got 0");
  EXPECT_EQ(error_of(R"({"q":[1,0,0]})"), "config.q: expected 4 elements, got 3");
  EXPECT_EQ(error_of(R"({"stages":[{},{"lr":0}]})"), "config.stages[1].lr: must be > 0, got 0");
  EXPECT_EQ(error_of(R"({"shuffle":1})"), "config.shuffle: expected boolean, got integer 1");
  EXPECT_EQ(error_of(R"({"optimizer":{"warmup":101}})"), "config.optimizer.warmup: too long");
  EXPECT_EQ(error_of(R"([1,2])"), "config: expected object, got array");
}

TEST(Config, EveryProblemIsReportedAtOnceInFieldOrder) {
  try {
    config::parse<Train>(json::parse(
        R"({"object":"banana","radii":[-1],"optimizer":{"lr":0,"warmup":200,"beta":1},"colour":3})"));
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    std::vector<std::string> fields;
    for (const auto& p : e.problems()) fields.push_back(p.field);
    // The cross-field check (warmup > 100) waits until the struct's fields read: the optimizer
    // had a bad lr, so only the field problems are reported.
    EXPECT_EQ(fields, (std::vector<std::string>{"config.object", "config.radii[0]",
                                                "config.optimizer.lr", "config.optimizer.beta",
                                                "config.colour"}));
    EXPECT_EQ(e.field(), "config.object");
    EXPECT_EQ(e.reason(), "must be one of [pear, peach], got \"banana\"");
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("5 problems: config.object: must be one of", 0), 0u) << what;
    EXPECT_NE(what.find("; config.colour: unknown key"), std::string::npos) << what;
  }
  // The cross-field check runs once the struct's own fields all read.
  EXPECT_EQ(error_of(R"({"optimizer":{"warmup":200},"shuffle":1})"),
            "config.shuffle: expected boolean, got integer 1");
  EXPECT_EQ(error_of(R"({"optimizer":{"warmup":200}})"), "config.optimizer.warmup: too long");
}

TEST(Config, UnknownKeysAreRejected) {
  const std::string e = error_of(R"({"optimizer":{"lr":1,"momentum":0.9}})");
  EXPECT_EQ(e.rfind("config.optimizer.momentum: unknown key (valid keys: lr, warmup)", 0), 0u) << e;
}

TEST(Config, IntegerRangeOfTheTypeIsChecked) {
  EXPECT_NE(error_of(R"({"optimizer":{"warmup":99999999999}})").find("out of range"),
            std::string::npos);
}

TEST(Config, RoundTripsThroughJson) {
  Train t;
  t.object = "peach";
  t.seed = 3;
  t.radii = {0.2, 0.4, 0.8};
  const json j = config::to_json(t);
  const Train u = config::parse<Train>(j);
  EXPECT_EQ(config::to_json(u), j);
  EXPECT_EQ(j["seed"], 3);
}

TEST(Config, SchemaCarriesTypesDefaultsAndBounds) {
  const json s = config::schema<Train>();
  EXPECT_EQ(s["type"], "object");
  EXPECT_EQ(s["additionalProperties"], false);
  EXPECT_EQ(s["properties"]["optimizer"]["properties"]["lr"]["exclusiveMinimum"], 0.0);
  EXPECT_EQ(s["properties"]["optimizer"]["properties"]["lr"]["default"], 1e-3);
  EXPECT_EQ(s["properties"]["object"]["enum"].size(), 2u);
  EXPECT_EQ(s["properties"]["radii"]["items"]["type"], "number");
  EXPECT_EQ(s["properties"]["seed"]["nullable"], true);
  EXPECT_EQ(s["properties"]["stages"]["items"]["type"], "object");
}

TEST(Config, OverridesSetNestedFields) {
  json doc = json::parse(R"({"kind":"k","config":{"radii":[1,2]}})");
  config::apply_override(&doc, "config.optimizer.lr=0.01");
  config::apply_override(&doc, "config.radii.1=5");
  config::apply_override(&doc, "config.object=peach");
  config::apply_override(&doc, "config.seed=null");
  EXPECT_EQ(doc["config"]["optimizer"]["lr"], 0.01);
  EXPECT_EQ(doc["config"]["radii"][1], 5);
  EXPECT_EQ(doc["config"]["object"], "peach");
  EXPECT_TRUE(doc["config"]["seed"].is_null());
  EXPECT_THROW(config::apply_override(&doc, "config.radii.7=1"), ConfigError);
  EXPECT_THROW(config::apply_override(&doc, "noequals"), ConfigError);
  EXPECT_THROW(config::apply_override(&doc, "config..x=1"), ConfigError);
  EXPECT_THROW(config::apply_override(&doc, "config.object.x=1"), ConfigError);
}

}  // namespace
}  // namespace reorient

namespace reorient {
namespace {

TEST(ConfigEnum, ReadsWritesAndDescribesFromOneDeclaration) {
  const auto c = config::parse<WithEnums>(
      json::parse(R"({"mode":"careful","stages":["exact","fast"],"fallback":"fast"})"));
  EXPECT_EQ(c.mode, Mode::kCareful);
  ASSERT_EQ(c.stages.size(), 2u);
  EXPECT_EQ(c.stages[0], Mode::kExact);
  EXPECT_EQ(c.fallback, Mode::kFast);
  const json j = config::to_json(c);
  EXPECT_EQ(j["mode"], "careful");
  EXPECT_EQ(j["stages"][1], "fast");
  EXPECT_EQ(config::to_json(config::parse<WithEnums>(j)), j);
  EXPECT_EQ(config::to_json(WithEnums{})["fallback"], nullptr);

  const json s = config::schema<WithEnums>();
  EXPECT_EQ(s["properties"]["mode"]["type"], "string");
  EXPECT_EQ(s["properties"]["mode"]["enum"], json::array({"fast", "exact", "careful"}));
  EXPECT_EQ(s["properties"]["mode"]["default"], "exact");
  EXPECT_EQ(s["properties"]["stages"]["items"]["enum"].size(), 3u);
  EXPECT_EQ(s["properties"]["fallback"]["nullable"], true);
}

TEST(ConfigEnum, ErrorsNameTheFieldAndTheChoices) {
  auto error = [](const char* text) -> std::string {
    try {
      config::parse<WithEnums>(json::parse(text));
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(error(R"({"mode":"slow"})"),
            "config.mode: must be one of [fast, exact, careful], got \"slow\"");
  EXPECT_EQ(error(R"({"stages":["fast",3]})"), "config.stages[1]: expected string, got integer 3");
  EXPECT_EQ(error(R"({"mode":"fast"})"), "");
}

struct Files {
  std::string label = "a";
  std::string mesh = "m.obj";
  std::optional<std::string> extra;
  std::vector<std::string> more;
  struct Inner {
    std::string checkpoint;
    template <class V>
    void visit(V& v) { v("checkpoint", checkpoint, "", Rule().path()); }
  } inner;
  std::vector<Inner> stages = {Inner{}, Inner{}};
  template <class V>
  void visit(V& v) {
    v("label", label);
    v("mesh", mesh, "", Rule().path());
    v("extra", extra, "", Rule().path());
    v("more", more, "", Rule().path());
    v("inner", inner);
    v("stages", stages);
  }
};

TEST(Config, PathFieldsAreFoundThroughTheSchema) {
  const json schema = config::schema<Files>();
  EXPECT_EQ(schema["properties"]["mesh"]["format"], "path");
  EXPECT_EQ(schema["properties"]["more"]["items"]["format"], "path");
  EXPECT_FALSE(schema["properties"]["label"].contains("format"));
  Files f;
  f.extra = "/x/e";
  f.more = {"m1", "", "m3"};
  f.stages[1].checkpoint = "s1.pt";
  std::vector<std::string> got;
  for (const auto& p : config::path_fields(schema, config::to_json(f)))
    got.push_back(p.field + "=" + p.value);
  // Empty strings are unset paths; the label is not a path.
  EXPECT_EQ(got, (std::vector<std::string>{"config.mesh=m.obj", "config.extra=/x/e",
                                           "config.more[0]=m1", "config.more[2]=m3",
                                           "config.stages[1].checkpoint=s1.pt"}));
  f.extra.reset();
  EXPECT_EQ(config::path_fields(schema, config::to_json(f)).size(), 4u);  // null: no path
}

TEST(ConfigEnum, ConvertsOutsideConfigs) {
  EXPECT_STREQ(enum_name(Mode::kFast), "fast");
  EXPECT_STREQ(enum_name(static_cast<Mode>(17)), "<invalid enum value>");
  EXPECT_EQ(find_enum<Mode>("exact"), Mode::kExact);
  EXPECT_FALSE(find_enum<Mode>("Exact").has_value());
  EXPECT_EQ(parse_enum<Mode>("careful", "x"), Mode::kCareful);
  EXPECT_THROW(parse_enum<Mode>("", "x"), ConfigError);
  EXPECT_EQ(enum_name_list<Mode>(), (std::vector<std::string>{"fast", "exact", "careful"}));
}

}  // namespace
}  // namespace reorient
