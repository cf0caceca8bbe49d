#include "engine/learn/ppo_runner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "engine/learn/checkpoint.h"
#include "engine/learn/classic_control.h"
#include "tests/memory_context.h"

namespace reorient::learn {
namespace {

namespace fs = std::filesystem;
using test::MemoryContext;

PpoConfig tiny_ppo(int iterations) {
  PpoConfig c = ppo_preset("small");
  c.policy.actor_hidden = {16, 16};
  c.policy.critic_hidden = {16, 16};
  c.runner.num_steps_per_env = 16;
  c.runner.iterations = iterations;
  c.runner.save_interval = 1;
  c.runner.seed = 5;
  return c;
}

PointReachConfig tiny_env() {
  PointReachConfig e;
  e.num_envs = 8;
  e.episode_steps = 20;  // several episode ends (and resets) per iteration
  e.seed = 4;
  return e;
}

TEST(PpoRunner, ResumeGivesTheSameNextIterationAsUninterrupted) {
  const fs::path root = fs::temp_directory_path() / "reorient_ppo_resume";
  // Uninterrupted: 4 iterations.
  MemoryContext full(root / "full");
  {
    PointReachEnv env(tiny_env());
    IdentityActorInput input(env.spec());
    PpoRunner runner(env, input, tiny_ppo(4));
    ASSERT_TRUE(runner.train(full));
  }
  // Interrupted after 3, resumed in fresh objects (different env seed: the state must come
  // from the checkpoint) for the 4th.
  MemoryContext first(root / "first");
  {
    PointReachEnv env(tiny_env());
    IdentityActorInput input(env.spec());
    PpoRunner runner(env, input, tiny_ppo(3));
    ASSERT_TRUE(runner.train(first));
  }
  MemoryContext second(root / "second");
  second.resume = root / "first" / "policy.pt";
  {
    PointReachConfig other = tiny_env();
    other.seed = 99;
    PointReachEnv env(other);
    IdentityActorInput input(env.spec());
    PpoConfig cfg = tiny_ppo(4);
    PpoRunner runner(env, input, cfg);
    ASSERT_TRUE(runner.train(second));
    EXPECT_EQ(runner.iteration(), 4);
  }
  ASSERT_FALSE(second.logs.empty());
  EXPECT_NE(second.logs[0].find("env state restored"), std::string::npos) << second.logs[0];
  for (const char* m : {"value_loss", "surrogate_loss", "kl", "learning_rate", "entropy",
                        "action_std", "mean_reward", "episode_return"}) {
    ASSERT_FALSE(std::isnan(full.value(4, m))) << m;
    EXPECT_EQ(full.value(4, m), second.value(4, m)) << m;
  }
  EXPECT_TRUE(std::isnan(second.value(3, "kl")));  // iteration 3 was not rerun
  EXPECT_EQ(read_checkpoint_meta(root / "second" / "policy.pt")["iteration"], 4);
}

TEST(PpoRunner, ReportsTheIterationMetrics) {
  MemoryContext ctx(fs::temp_directory_path() / "reorient_ppo_metrics");
  PointReachEnv env(tiny_env());
  IdentityActorInput input(env.spec());
  PpoRunner runner(env, input, tiny_ppo(2));
  std::vector<IterationStats> seen;
  runner.train(ctx, "policy.pt", [&](const IterationStats& s) { seen.push_back(s); });
  ASSERT_EQ(seen.size(), 2u);
  for (const char* m : {"mean_reward", "episode_return", "episode_length", "success_rate", "kl",
                        "kl_start", "learning_rate", "entropy", "value_loss", "action_std", "env_steps_per_s",
                        "collection_s", "learn_s"})
    EXPECT_FALSE(std::isnan(ctx.value(2, m))) << m;
  EXPECT_DOUBLE_EQ(ctx.value(2, "episode_length"), 20.0);
  EXPECT_GT(seen[1].episodes_finished, 0);
  // The model is asymmetric: critic reads 9 dims, actor 4.
  EXPECT_EQ(runner.model()->actor_dim(), 4);
  EXPECT_EQ(runner.model()->critic_dim(), 9);
}

TEST(PpoRunner, StdDecayBoundsTheStdOfEveryIteration) {
  MemoryContext ctx(fs::temp_directory_path() / "reorient_ppo_std_decay");
  PointReachEnv env(tiny_env());
  IdentityActorInput input(env.spec());
  PpoConfig cfg = tiny_ppo(5);
  cfg.policy.init_std = 0.5;
  cfg.algorithm.entropy_coef = 0.5;  // pushes the std up: only the bound holds it
  cfg.policy.std_decay = {0.1, 1, 4};
  PpoRunner runner(env, input, cfg);
  ASSERT_TRUE(runner.train(ctx));
  for (int it = 1; it <= 5; ++it) {
    const double bound = std_bound(cfg.policy, it);
    EXPECT_LE(ctx.value(it, "action_std"), bound * (1 + 1e-6)) << it;
  }
  EXPECT_NEAR(ctx.value(5, "action_std"), 0.1, 1e-6);
  EXPECT_NEAR(runner.model()->action_std().max().item<double>(), 0.1, 1e-6);

  // Without the bound the same entropy bonus raises the std above its start.
  MemoryContext free_ctx(fs::temp_directory_path() / "reorient_ppo_std_free");
  PointReachEnv env2(tiny_env());
  cfg.policy.std_decay = {};
  PpoRunner free_runner(env2, input, cfg);
  ASSERT_TRUE(free_runner.train(free_ctx));
  EXPECT_GT(free_ctx.value(5, "action_std"), 0.5);
}

/// An env wrapper that turns rewards into NaN from its `poison_at`-th step on.
class PoisonedEnv : public VecEnv {
 public:
  PoisonedEnv(const PointReachConfig& c, int poison_at) : inner_(c), poison_at_(poison_at) {}
  VecEnvSpec spec() const override { return inner_.spec(); }
  VecStep reset() override { return inner_.reset(); }
  VecStep step(const torch::Tensor& a) override {
    VecStep s = inner_.step(a);
    if (++steps_ >= poison_at_) s.reward.fill_(std::numeric_limits<float>::quiet_NaN());
    return s;
  }

 private:
  PointReachEnv inner_;
  int poison_at_, steps_ = 0;
};

TEST(PpoRunner, NonFiniteLossStopsWithRunErrorAndKeepsTheLastCheckpoint) {
  MemoryContext ctx(fs::temp_directory_path() / "reorient_ppo_nan");
  PoisonedEnv env(tiny_env(), /*poison_at=*/2 * 16 + 3);  // during iteration 3
  IdentityActorInput input(env.spec());
  PpoRunner runner(env, input, tiny_ppo(5));
  try {
    runner.train(ctx);
    ADD_FAILURE() << "no error";
  } catch (const RunError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("non-finite"), std::string::npos) << msg;
    EXPECT_NE(msg.find("iteration 3"), std::string::npos) << msg;
    EXPECT_NE(msg.find("(iteration 2) is kept"), std::string::npos) << msg;
  }
  EXPECT_EQ(read_checkpoint_meta(ctx.artifacts_dir() / "policy.pt")["iteration"], 2);
}

/// Another actor input plugs in without touching PPO: here the actor sees only g - p.
class RelativeOnlyInput : public ActorInput {
 public:
  std::string name() const override { return "relative_only"; }
  int dim() const override { return 2; }
  torch::Tensor features(const VecStep& s) override { return s.actor_obs.slice(1, 0, 2).clone(); }
};

TEST(PpoRunner, OtherActorInputsPlugIn) {
  MemoryContext ctx(fs::temp_directory_path() / "reorient_ppo_input");
  PointReachEnv env(tiny_env());
  RelativeOnlyInput input;
  PpoRunner runner(env, input, tiny_ppo(1));
  ASSERT_TRUE(runner.train(ctx));
  EXPECT_EQ(runner.model()->actor_dim(), 2);
  const json meta = read_checkpoint_meta(ctx.artifacts_dir() / "policy.pt");
  EXPECT_EQ(meta["actor_input"], "relative_only");
  // A checkpoint of another actor width is refused with a clear error.
  PointReachEnv env2(tiny_env());
  IdentityActorInput identity(env2.spec());
  PpoRunner other(env2, identity, tiny_ppo(1));
  EXPECT_THROW(other.load(ctx.artifacts_dir() / "policy.pt"), RunError);
  EXPECT_THROW(IdentityActorInput(env2.spec(), "teacher"), RunError);
}

TEST(PpoRunner, TooManyMiniBatchesNamesTheField) {
  PointReachConfig e = tiny_env();
  e.num_envs = 2;
  PointReachEnv env(e);
  IdentityActorInput input(env.spec());
  PpoConfig c = tiny_ppo(1);
  c.runner.num_steps_per_env = 1;
  try {
    PpoRunner runner(env, input, c, "config.ppo");
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& err) {
    EXPECT_EQ(err.field(), "config.ppo.algorithm.num_mini_batches");
  }
}

}  // namespace
}  // namespace reorient::learn
