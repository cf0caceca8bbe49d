#include "engine/jobs/registry.h"

#include <gtest/gtest.h>

#include <set>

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

// Every free-text string field of every kind: those that name files must say so (Rule().path()),
// or a server would let a job open them anywhere (server/path_guard.h). A new string field
// fails here until it is declared a path or added to the reviewed list of names that are not.
void string_fields(const json& s, const std::string& at, std::vector<std::string>* paths,
                   std::vector<std::string>* others) {
  const std::string type = s.value("type", "");
  if (type == "object") {
    for (const auto& [k, sub] : s["properties"].items()) string_fields(sub, at + "." + k, paths, others);
  } else if (type == "array") {
    string_fields(s["items"], at + "[]", paths, others);
  } else if (type == "string" && !s.contains("enum")) {
    (s.value("format", "") == "path" ? paths : others)->push_back(at);
  }
}

TEST(Registry, EveryFileFieldIsDeclaredAPath) {
  const std::set<std::string> not_paths = {
      "config.label",                           // a title
      "config.rig.cameras[].name",              // a camera's label
      "config.vision.rig.cameras[].name",       // the same, in the vision config
      "config.in_hand.vision.rig.cameras[].name",
      "config.env.task.object",                 // a library object name (checked at run time)
      "config.task.object",                     // the same (sim.interactive's task)
      "config.object",                          // a library object name (sim.interactive)
      "config.objects[]",                       // library object names
  };
  std::set<std::string> declared;
  for (const auto& name : builtin_registry().names()) {
    std::vector<std::string> paths, others;
    string_fields(builtin_registry().find(name)->schema(), "config", &paths, &others);
    for (const auto& f : others)
      EXPECT_TRUE(not_paths.count(f)) << name << ": " << f
                                      << " is a free string: declare it Rule().path() if it names "
                                         "a file, else add it to this test's reviewed list";
    for (const auto& f : paths) declared.insert(name + " " + f);
  }
  // The file fields known today (a path mark that goes missing fails too).
  for (const char* f :
       {"assets.sample config.mesh_path", "encoder.train config.mesh_paths[]",
        "encoder.eval config.checkpoint", "encoder.eval config.mesh_paths[]",
        "encoder.finetune config.checkpoint", "encoder.finetune config.dataset",
        "diagnostics.sweep config.checkpoint", "policy.train config.encoder.checkpoint",
        "policy.eval config.checkpoint", "policy.eval config.encoder.checkpoint",
        "sim.interactive config.checkpoint", "sim.interactive config.encoder.checkpoint"})
    EXPECT_TRUE(declared.count(f)) << f;
}

}  // namespace
}  // namespace reorient
