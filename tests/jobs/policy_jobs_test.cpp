#include "engine/jobs/policy_jobs.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "engine/jobs/registry.h"
#include "engine/learn/checkpoint.h"

namespace reorient {
namespace {

namespace fs = std::filesystem;

class MemoryContext : public RunContext {
 public:
  explicit MemoryContext(fs::path dir) : dir_(std::move(dir)) {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void metric(std::int64_t, std::string_view name, double) override { names.emplace_back(name); }
  void progress(double, std::string_view) override {}
  void log(std::string_view) override {}
  void snapshot(const Snapshot&) override {}
  void artifact(const std::string& f) override { artifacts.push_back(f); }
  void summary(const json& s) override { summary_json = s; }
  bool should_stop() const override { return false; }
  fs::path artifacts_dir() const override { return dir_; }
  std::vector<std::string> names, artifacts;
  json summary_json;

 private:
  fs::path dir_;
};

std::string field_of(const json& spec) {
  try {
    builtin_registry().validate(spec);
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "<no error>";
}

TEST(PolicyJobs, KindsAreRegisteredAndPresetsSupplyDefaults) {
  const auto& r = builtin_registry();
  for (const char* k : {"policy.train", "policy.eval", "ppo.classic"})
    ASSERT_NE(r.find(k), nullptr) << k;
  const JobSpec paper = r.validate({{"kind", "policy.train"}, {"config", {{"preset", "paper"}}}});
  EXPECT_EQ(paper.config["ppo"]["policy"]["actor_hidden"], json({1024, 512, 256, 128}));
  EXPECT_EQ(paper.config["ppo"]["runner"]["num_steps_per_env"], 64);
  const JobSpec small = r.validate(
      {{"kind", "policy.train"},
       {"config", {{"ppo", {{"runner", {{"iterations", 7}}}}}}}});
  EXPECT_EQ(small.config["ppo"]["policy"]["actor_hidden"], json({128, 128}));
  EXPECT_EQ(small.config["ppo"]["runner"]["iterations"], 7);
  EXPECT_EQ(field_of({{"kind", "policy.train"}, {"config", {{"preset", "huge"}}}}),
            "config.preset");
  EXPECT_EQ(
      field_of({{"kind", "policy.train"}, {"config", {{"env", {{"actor_layout", "proprio"}}}}}}),
      "config.env.actor_layout");
  EXPECT_EQ(field_of({{"kind", "policy.train"},
                      {"config", {{"ppo", {{"algorithm", {{"gamma", 2}}}}}}}}),
            "config.ppo.algorithm.gamma");
  EXPECT_EQ(field_of({{"kind", "policy.eval"}, {"config", json::object()}}), "config.checkpoint");
}

TEST(PolicyJobs, PpoClassicRunsEndToEnd) {
  const auto& r = builtin_registry();
  const JobSpec s = r.validate(
      {{"kind", "ppo.classic"},
       {"config", {{"env", {{"num_envs", 16}}},
                   {"eval_envs", 8},
                   {"ppo", {{"runner", {{"iterations", 3}, {"num_steps_per_env", 16}}}}}}}});
  MemoryContext ctx(fs::temp_directory_path() / "reorient_ppo_classic_job");
  r.find("ppo.classic")->run(s.config, ctx);
  EXPECT_EQ(ctx.summary_json["iterations"], 3);
  EXPECT_EQ(ctx.summary_json["eval_episodes"], 8);
  EXPECT_TRUE(fs::exists(ctx.artifacts_dir() / "policy.pt"));
}

TEST(PolicyJobs, TeacherTrainsAndEvaluatesOnTheHand) {
  const auto& r = builtin_registry();
  json env = {{"num_envs", 2}, {"task", {{"episode_length", 12}}}};
  const JobSpec train = r.validate(
      {{"kind", "policy.train"},
       {"config", {{"env", env},
                   {"ppo", {{"policy", {{"actor_hidden", {16}}, {"critic_hidden", {16}}}},
                            {"runner", {{"iterations", 2}, {"num_steps_per_env", 8}}}}}}}});
  MemoryContext tctx(fs::temp_directory_path() / "reorient_policy_train_job");
  r.find("policy.train")->run(train.config, tctx);
  const auto ckpt = tctx.artifacts_dir() / "policy.pt";
  ASSERT_TRUE(fs::exists(ckpt));
  const json meta = learn::read_checkpoint_meta(ckpt);
  EXPECT_EQ(meta["actor_dim"], 154);
  EXPECT_EQ(meta["critic_dim"], 190);
  EXPECT_EQ(meta["iteration"], 2);

  const JobSpec eval = r.validate(
      {{"kind", "policy.eval"},
       {"config", {{"checkpoint", ckpt.string()}, {"trials", 3}, {"env", env}}}});
  MemoryContext ectx(fs::temp_directory_path() / "reorient_policy_eval_job");
  r.find("policy.eval")->run(eval.config, ectx);
  const json& obj = ectx.summary_json["objects"][0];
  EXPECT_EQ(obj["trials"], 3);
  EXPECT_EQ(obj["successes"].get<int>() + obj["drops"].get<int>() + obj["timeouts"].get<int>() +
                obj["faults"].get<int>(),
            3);
  EXPECT_TRUE(fs::exists(ectx.artifacts_dir() / "policy_eval.csv"));
}

}  // namespace
}  // namespace reorient
