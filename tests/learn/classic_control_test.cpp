#include "engine/learn/classic_control.h"

#include <gtest/gtest.h>

namespace reorient::learn {
namespace {

PointReachConfig small_env(int n, std::uint64_t seed) {
  PointReachConfig c;
  c.num_envs = n;
  c.seed = seed;
  return c;
}

TEST(ClassicControl, SpecAndShapesAreAsymmetric) {
  PointReachEnv env(small_env(3, 1));
  const auto spec = env.spec();
  EXPECT_EQ(spec.num_envs, 3);
  EXPECT_EQ(spec.num_actions, 2);
  EXPECT_EQ(spec.actor_dim, 4);
  EXPECT_EQ(spec.critic_dim, 9);
  const auto s = env.reset();
  EXPECT_EQ(s.actor_obs.sizes(), (std::vector<int64_t>{3, 4}));
  EXPECT_EQ(s.critic_obs.sizes(), (std::vector<int64_t>{3, 9}));
  EXPECT_EQ(s.reward.sizes(), (std::vector<int64_t>{3}));
  // actor = [g - p, v]; critic = [p, v, g, g - p, t/T]
  EXPECT_TRUE(torch::allclose(s.actor_obs.slice(1, 0, 2), s.critic_obs.slice(1, 6, 8)));
  EXPECT_TRUE(torch::allclose(s.critic_obs.slice(1, 4, 6) - s.critic_obs.slice(1, 0, 2),
                              s.actor_obs.slice(1, 0, 2), 1e-5, 1e-6));
  EXPECT_THROW(env.step(torch::zeros({2, 2})), RunError);
}

TEST(ClassicControl, SeededAndReproducible) {
  PointReachEnv a(small_env(4, 9)), b(small_env(4, 9)), c(small_env(4, 10));
  const auto first = a.reset().critic_obs;
  EXPECT_TRUE(torch::equal(first, b.reset().critic_obs));
  EXPECT_FALSE(torch::equal(first, c.reset().critic_obs));
  torch::manual_seed(0);
  for (int t = 0; t < 150; ++t) {
    const auto act = torch::rand({4, 2}) * 2 - 1;
    const auto sa = a.step(act), sb = b.step(act);
    ASSERT_TRUE(torch::equal(sa.critic_obs, sb.critic_obs));
    ASSERT_TRUE(torch::equal(sa.reward, sb.reward));
  }
}

TEST(ClassicControl, TimeOutIsTruncatedAndLeavingTheArenaTerminates) {
  PointReachConfig cfg = small_env(2, 3);
  cfg.episode_steps = 5;
  PointReachEnv env(cfg);
  env.reset();
  for (int t = 1; t <= 5; ++t) {
    const auto s = env.step(torch::zeros({2, 2}));
    const bool last = t == 5;
    EXPECT_EQ(s.truncated.all().item<bool>(), last);
    EXPECT_FALSE(s.terminated.any().item<bool>());
    EXPECT_EQ(s.finished.size(), last ? 2u : 0u);
    if (last) {
      EXPECT_EQ(s.finished[0].length, 5);
      EXPECT_EQ(s.critic_obs[0][8].item<float>(), 0.0f);  // new episode's first observation
    }
  }
  PointReachConfig push = small_env(1, 3);
  PointReachEnv env2(push);
  env2.reset();
  bool terminated = false;
  for (int t = 0; t < 100 && !terminated; ++t) {
    const auto s = env2.step(torch::ones({1, 2}));  // full force: leaves the arena
    terminated = s.terminated[0].item<bool>();
    if (terminated) {
      EXPECT_FALSE(s.truncated[0].item<bool>());
      ASSERT_EQ(s.finished.size(), 1u);
      EXPECT_FALSE(s.finished[0].success());
      EXPECT_LT(s.finished[0].length, 100);
    }
  }
  EXPECT_TRUE(terminated);
}

TEST(ClassicControl, StateRoundTripContinuesIdentically) {
  PointReachEnv a(small_env(3, 5)), b(small_env(3, 77));
  a.reset();
  for (int t = 0; t < 30; ++t) a.step(torch::full({3, 2}, 0.3f));
  b.load_state(a.save_state());
  for (int t = 0; t < 120; ++t) {
    const auto act = torch::full({3, 2}, -0.2f + 0.01f * t);
    const auto sa = a.step(act), sb = b.step(act);
    ASSERT_TRUE(torch::equal(sa.critic_obs, sb.critic_obs)) << t;
  }
  PointReachEnv wrong(small_env(2, 5));
  EXPECT_THROW(wrong.load_state(a.save_state()), RunError);
}

TEST(ClassicControl, PdControllerReachesTheGoal) {
  PointReachEnv env(small_env(32, 11));
  auto s = env.reset();
  int successes = 0, episodes = 0;
  for (int t = 0; t < 100; ++t) {
    s = env.step(PointReachEnv::pd_action(s.actor_obs, 3.0, 1.0));
    for (const auto& f : s.finished) {
      ++episodes;
      successes += f.success();
    }
  }
  EXPECT_EQ(episodes, 32);
  EXPECT_GE(successes, 30);
}

}  // namespace
}  // namespace reorient::learn
