#include "engine/eval/policy_eval.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "engine/core/error.h"
#include "engine/core/fs.h"
#include "engine/learn/classic_control.h"
#include "tests/memory_context.h"

namespace reorient::eval {
namespace {

namespace fs = std::filesystem;
using test::MemoryContext;

FinishedEpisode episode(int successes, bool dropped, bool fault, int length, double rot) {
  FinishedEpisode e;
  e.successes = successes;
  e.dropped = dropped;
  e.fault = fault;
  e.length = length;
  e.rot_dist = rot;
  e.ret = 0.5 * length;
  return e;
}

TEST(EpisodeTally, EveryEpisodeHasExactlyOneOutcome) {
  EpisodeTally t;
  t.add({episode(1, false, false, 40, 0.1), episode(1, false, false, 60, 0.05),
         episode(0, true, false, 30, 1.0), episode(0, false, false, 600, 0.8),
         episode(0, false, false, 600, 0.4), episode(0, false, true, 7, 0.0),
         episode(2, true, false, 90, 2.0)});  // reached goals, then fell: a success
  EXPECT_EQ(t.episodes, 7);
  EXPECT_EQ(t.reoriented, 3);
  EXPECT_EQ(t.drops, 1);
  EXPECT_EQ(t.timeouts, 2);
  EXPECT_EQ(t.faults, 1);
  EXPECT_EQ(t.reoriented + t.drops + t.timeouts + t.faults, t.episodes);
  EXPECT_EQ(t.dropped, 2);  // every fall, success or not
  EXPECT_EQ(t.goals, 4);
  EXPECT_EQ(t.length, 40 + 60 + 30 + 600 + 600 + 7 + 90);
  EXPECT_DOUBLE_EQ(t.ret, 0.5 * t.length);
  EXPECT_DOUBLE_EQ(t.success_rate(), 3.0 / 7);
  EXPECT_DOUBLE_EQ(t.avg_steps().get<double>(), (40 + 60 + 90) / 3.0);
  EXPECT_DOUBLE_EQ(t.timeout_mean_rot_dist().get<double>(), 0.6);
  const json j = t.protocol_json();
  EXPECT_EQ(j["trials"], 7);
  EXPECT_EQ(j["successes"], 3);
  EXPECT_EQ(j["drops"], 1);
  EXPECT_EQ(j["timeouts"], 2);
  EXPECT_EQ(j["faults"], 1);
  EXPECT_TRUE(EpisodeTally{}.avg_steps().is_null());
  EXPECT_TRUE(EpisodeTally{}.timeout_mean_rot_dist().is_null());
  EXPECT_EQ(EpisodeTally{}.success_rate(), 0.0);
}

TEST(EpisodeRecord, ReadsWhatItWritesAndOlderWindows) {
  FinishedEpisode e = episode(2, true, false, 31, 0.25);
  e.consecutive_successes = 0.5;
  const FinishedEpisode back = episode_from_json(to_json(e));
  EXPECT_EQ(back.successes, 2);
  EXPECT_TRUE(back.dropped);
  EXPECT_EQ(back.length, 31);
  EXPECT_DOUBLE_EQ(back.rot_dist, 0.25);
  EXPECT_DOUBLE_EQ(back.consecutive_successes, 0.5);
  // A point-reach window of an older checkpoint: {"return", "length", "success", ...}.
  const FinishedEpisode old = episode_from_json(
      json{{"return", 1.5}, {"length", 100}, {"success", true}, {"final_distance", 0.05}});
  EXPECT_TRUE(old.success());
  EXPECT_DOUBLE_EQ(old.ret, 1.5);
  EXPECT_THROW(episode_from_json(json{{"length", "long"}}), ConfigError);
}

TEST(ProtocolEnv, OneEnvPerTrialEndedAtTheFirstSuccess) {
  EnvPoolConfig c;
  c.task.max_consecutive_success = 50;
  c.seed = 9;
  const EnvPoolConfig p = protocol_env(c, "pear", 37);
  EXPECT_EQ(p.task.object, "pear");
  EXPECT_EQ(p.task.max_consecutive_success, 1);
  EXPECT_EQ(p.num_envs, 37);
  EXPECT_EQ(p.seed, 9);
}

TEST(RunEpisodes, ReturnsEachEnvsFirstEpisodeInEnvOrder) {
  learn::PointReachConfig c;
  c.num_envs = 5;
  c.episode_steps = 12;
  learn::PointReachEnv env(c);
  learn::IdentityActorInput input(env.spec());
  torch::manual_seed(3);
  learn::ActorCritic model(input.dim(), env.spec().critic_dim, env.spec().num_actions,
                           learn::PolicyNetConfig{});
  int calls = 0;
  std::vector<bool> last_done;
  const auto eps = run_episodes(model, input, env, 100, [&](int t, const std::vector<bool>& d) {
    EXPECT_EQ(t, calls++);
    last_done = d;
  });
  ASSERT_EQ(eps.size(), 5u);
  for (std::size_t k = 0; k < eps.size(); ++k) {
    EXPECT_EQ(eps[k].env, static_cast<int>(k));
    EXPECT_LE(eps[k].length, 12);
  }
  EXPECT_EQ(last_done, std::vector<bool>(5, true));
  // Stopped before any episode ends: nothing is returned.
  learn::PointReachEnv env2(c);
  EXPECT_TRUE(run_episodes(model, input, env2, 3).empty());
}

/// A VecEnv that reports one more finished episode than done flags.
class LyingEnv : public learn::VecEnv {
 public:
  learn::VecEnvSpec spec() const override {
    learn::VecEnvSpec s;
    s.num_envs = 2;
    s.num_actions = 1;
    s.actor_dim = 1;
    s.critic_dim = 1;
    return s;
  }
  learn::VecStep reset() override { return make(false); }
  learn::VecStep step(const torch::Tensor&) override { return make(true); }

 private:
  learn::VecStep make(bool lie) {
    learn::VecStep s;
    s.actor_obs = torch::zeros({2, 1});
    s.critic_obs = torch::zeros({2, 1});
    s.reward = torch::zeros({2});
    s.terminated = torch::zeros({2}, torch::kBool);
    s.truncated = torch::zeros({2}, torch::kBool);
    if (lie) s.finished.push_back(FinishedEpisode{});
    return s;
  }
};

TEST(RunEpisodes, RefusesAnEnvWhoseEpisodesDisagreeWithItsFlags) {
  LyingEnv env;
  learn::IdentityActorInput input(env.spec());
  learn::ActorCritic model(1, 1, 1, learn::PolicyNetConfig{});
  EXPECT_THROW(run_episodes(model, input, env, 5), RunError);
}

EpisodeTally tally_of(int reoriented, int total) {
  EpisodeTally t;
  for (int i = 0; i < total; ++i) t.add(episode(i < reoriented ? 1 : 0, false, false, 50, 0.5));
  return t;
}

TEST(BestCheckpoint, KeepsStrictImprovementsAndSurvivesAResume) {
  const fs::path root = fs::temp_directory_path() / "reorient_best_checkpoint_test";
  MemoryContext first(root / "a");
  BestCheckpoint best(first);
  EXPECT_TRUE(best.best().is_null());
  EXPECT_TRUE(best.improves(tally_of(0, 10)));  // the first evaluation always
  write_file_atomic(best.checkpoint_path(), "policy at 100");
  best.record(100, tally_of(0, 10), 7);
  EXPECT_FALSE(best.improves(tally_of(0, 10)));
  EXPECT_TRUE(best.improves(tally_of(4, 10)));
  write_file_atomic(best.checkpoint_path(), "policy at 200");
  best.record(200, tally_of(4, 10), 7);
  EXPECT_FALSE(best.improves(tally_of(4, 10)));  // a tie keeps the earlier one
  EXPECT_FALSE(best.improves(tally_of(3, 10)));
  EXPECT_EQ(best.best()["iteration"], 200);
  EXPECT_EQ(best.best()["successes"], 4);
  EXPECT_EQ(best.best()["seed"], 7);
  EXPECT_TRUE(first.has_artifact("policy_best.pt"));
  EXPECT_TRUE(first.has_artifact("policy_best.json"));
  const json on_disk = json::parse(read_file(first.artifacts_dir() / "policy_best.json"));
  EXPECT_EQ(on_disk, best.best());

  // A resumed run in another folder continues from the best of the run it resumes.
  MemoryContext second(root / "b");
  second.resume = first.artifacts_dir() / "policy.pt";
  BestCheckpoint resumed(second);
  EXPECT_EQ(resumed.best()["iteration"], 200);
  EXPECT_EQ(read_file(second.artifacts_dir() / "policy_best.pt"), "policy at 200");
  EXPECT_FALSE(resumed.improves(tally_of(4, 10)));
  EXPECT_TRUE(resumed.improves(tally_of(5, 10)));
  // Resumed in the same folder: the files are its own.
  MemoryContext third(root / "c");
  BestCheckpoint own(third);
  write_file_atomic(own.checkpoint_path(), "x");
  own.record(5, tally_of(1, 2), 1);
  third.resume = third.artifacts_dir() / "policy.pt";
  BestCheckpoint again(third);
  EXPECT_EQ(again.best()["iteration"], 5);
  fs::remove_all(root);
}

TEST(ReportValidation, WritesTheProtocolMetrics) {
  MemoryContext ctx(fs::temp_directory_path() / "reorient_report_validation_test");
  report_validation(ctx, 3, tally_of(0, 4));
  EXPECT_DOUBLE_EQ(ctx.value(3, metric::kSuccessRate), 0.0);
  EXPECT_DOUBLE_EQ(ctx.value(3, metric::kTimeouts), 4.0);
  EXPECT_FALSE(ctx.has_metric(metric::kAvgSteps));  // no success, no mean
  report_validation(ctx, 4, tally_of(2, 4));
  EXPECT_DOUBLE_EQ(ctx.value(4, metric::kSuccessRate), 0.5);
  EXPECT_DOUBLE_EQ(ctx.value(4, metric::kAvgSteps), 50.0);
  EXPECT_EQ(metric::successes_of("pear"), "successes_pear");
}

}  // namespace
}  // namespace reorient::eval
