#include "engine/jobs/registry.h"

#include <gtest/gtest.h>

namespace reorient {
namespace {

struct ToyConfig {
  int steps = 3;
  std::string mode = "a";
  template <class V>
  void visit(V& v) {
    v("steps", steps, "number of steps", Rule().ge(1));
    v("mode", mode, "mode", Rule().one_of({"a", "b"}));
  }
};

JobRegistry toy_registry(int* ran) {
  JobRegistry r;
  r.add<ToyConfig>("toy.count", "counts", [ran](const ToyConfig& c, RunContext&) { *ran = c.steps; });
  return r;
}

std::string field_of(const JobRegistry& r, const char* spec) {
  try {
    r.validate(json::parse(spec));
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "<no error>";
}

TEST(Registry, ValidateFillsDefaults) {
  int ran = 0;
  const JobRegistry r = toy_registry(&ran);
  const JobSpec s = r.validate(json::parse(R"({"kind":"toy.count","config":{"steps":5}})"));
  EXPECT_EQ(s.kind, "toy.count");
  EXPECT_EQ(s.config["steps"], 5);
  EXPECT_EQ(s.config["mode"], "a");
  const JobSpec t = r.validate(json::parse(R"({"kind":"toy.count"})"));
  EXPECT_EQ(t.config["steps"], 3);
}

TEST(Registry, InvalidSpecsNameTheField) {
  int ran = 0;
  const JobRegistry r = toy_registry(&ran);
  EXPECT_EQ(field_of(r, R"({"config":{}})"), "kind");
  EXPECT_EQ(field_of(r, R"({"kind":"nope"})"), "kind");
  EXPECT_EQ(field_of(r, R"({"kind":7})"), "kind");
  EXPECT_EQ(field_of(r, R"({"kind":"toy.count","extra":1})"), "extra");
  EXPECT_EQ(field_of(r, R"({"kind":"toy.count","config":{"steps":0}})"), "config.steps");
  EXPECT_EQ(field_of(r, R"({"kind":"toy.count","config":{"mode":"c"}})"), "config.mode");
  EXPECT_EQ(field_of(r, R"({"kind":"toy.count","config":{"stepz":2}})"), "config.stepz");
  EXPECT_EQ(field_of(r, R"({"kind":"toy.count","config":[]})"), "config");
  EXPECT_EQ(field_of(r, R"({"kind":"toy.count","name":3})"), "name");
  EXPECT_EQ(field_of(r, R"([])"), "");
}

TEST(Registry, DescribeListsSchemaAndDefaults) {
  int ran = 0;
  const JobRegistry r = toy_registry(&ran);
  const json d = r.describe();
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0]["kind"], "toy.count");
  EXPECT_EQ(d[0]["defaults"]["steps"], 3);
  EXPECT_EQ(d[0]["schema"]["properties"]["steps"]["minimum"], 1.0);
}

struct NeedsPath {
  std::string path;
  template <class V>
  void visit(V& v) {
    v("path", path, "a required path", Rule().non_empty());
  }
};

TEST(Registry, MissingRequiredFieldIsNamed) {
  JobRegistry r;
  r.add<NeedsPath>("toy.path", "needs a path", [](const NeedsPath&, RunContext&) {});
  try {
    r.validate(json::parse(R"({"kind":"toy.path"})"));
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "config.path: required (must not be empty)");
  }
  EXPECT_EQ(r.describe()[0]["defaults"]["path"], "");
  EXPECT_EQ(r.validate(json::parse(R"({"kind":"toy.path","config":{"path":"x"}})")).config["path"], "x");
}

TEST(Registry, DuplicateKindIsALogicError) {
  int ran = 0;
  JobRegistry r = toy_registry(&ran);
  EXPECT_THROW(r.add<ToyConfig>("toy.count", "again", [](const ToyConfig&, RunContext&) {}),
               std::logic_error);
}

TEST(Registry, BuiltinKindsValidateTheirOwnDefaults) {
  const JobRegistry& r = builtin_registry();
  ASSERT_FALSE(r.names().empty());
  for (const auto& name : r.names()) {
    json spec = {{"kind", name}, {"config", json::object()}};
    JobSpec s;
    try {
      s = r.validate(spec);
    } catch (const ConfigError& e) {
      // Only a required field may stop an empty config.
      EXPECT_NE(e.reason().find("required"), std::string::npos) << name << ": " << e.what();
      continue;
    }
    EXPECT_NO_THROW(r.validate(s.to_json())) << name << ": resolved spec must re-validate";
  }
}

}  // namespace
}  // namespace reorient
