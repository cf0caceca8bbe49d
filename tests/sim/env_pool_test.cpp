#include "engine/sim/env_pool.h"

#include <gtest/gtest.h>

#include <limits>

namespace reorient {
namespace {

EnvPoolConfig small_config(int envs, int threads) {
  EnvPoolConfig c;
  c.num_envs = envs;
  c.threads = threads;
  c.seed = 11;
  c.task.episode_length = 15;  // several auto-resets in a short run
  c.task.randomization = paper_randomization();
  return c;
}

torch::Tensor random_actions(int envs, int na, Rng& rng) {
  torch::Tensor a = torch::empty({envs, na}, torch::kFloat32);
  float* p = a.data_ptr<float>();
  for (int i = 0; i < envs * na; ++i) p[i] = float(rng.uniform(-1, 1));
  return a;
}

struct Trace {
  std::vector<PoolStep> steps;
};

Trace run(const EnvPoolConfig& c, int steps) {
  EnvPool pool(c);
  Rng rng(3);
  Trace t;
  t.steps.push_back(pool.reset());
  for (int s = 0; s < steps; ++s)
    t.steps.push_back(pool.step(random_actions(c.num_envs, pool.num_actions(), rng)));
  return t;
}

void expect_identical(const Trace& a, const Trace& b) {
  ASSERT_EQ(a.steps.size(), b.steps.size());
  int ended = 0;
  for (std::size_t s = 0; s < a.steps.size(); ++s) {
    const PoolStep &x = a.steps[s], &y = b.steps[s];
    ASSERT_TRUE(torch::equal(x.actor_obs, y.actor_obs)) << "step " << s;
    ASSERT_TRUE(torch::equal(x.critic_obs, y.critic_obs)) << "step " << s;
    ASSERT_TRUE(torch::equal(x.reward, y.reward)) << "step " << s;
    ASSERT_TRUE(torch::equal(x.terminated, y.terminated)) << "step " << s;
    ASSERT_TRUE(torch::equal(x.truncated, y.truncated)) << "step " << s;
    ASSERT_EQ(x.finished.size(), y.finished.size()) << "step " << s;
    for (std::size_t k = 0; k < x.finished.size(); ++k) {
      EXPECT_EQ(x.finished[k].env, y.finished[k].env);
      EXPECT_EQ(x.finished[k].ret, y.finished[k].ret);
      EXPECT_EQ(x.finished[k].length, y.finished[k].length);
    }
    ended += int(x.finished.size());
  }
  EXPECT_GT(ended, 0) << "the run should cross episode ends";
}

TEST(EnvPool, ShapesAndDtypes) {
  EnvPoolConfig c = small_config(3, 1);
  EnvPool pool(c);
  const PoolStep r = pool.reset();
  EXPECT_EQ(r.actor_obs.sizes(), (std::vector<std::int64_t>{3, 154}));
  EXPECT_EQ(r.critic_obs.sizes(), (std::vector<std::int64_t>{3, 190}));
  EXPECT_EQ(r.actor_obs.dtype(), torch::kFloat32);
  EXPECT_EQ(r.reward.sizes(), (std::vector<std::int64_t>{3}));
  EXPECT_EQ(r.reward.dtype(), torch::kFloat32);
  EXPECT_EQ(r.terminated.dtype(), torch::kBool);
  EXPECT_EQ(r.truncated.dtype(), torch::kBool);
  EXPECT_EQ(r.reward.abs().sum().item<float>(), 0.f);
  const PoolStep s = pool.step(torch::zeros({3, 20}, torch::kFloat64));  // converted
  EXPECT_TRUE(torch::isfinite(s.actor_obs).all().item<bool>());
  EXPECT_TRUE(torch::isfinite(s.critic_obs).all().item<bool>());
  EXPECT_NE(s.reward.abs().sum().item<float>(), 0.f);
  EXPECT_THROW(pool.step(torch::zeros({3, 19})), std::invalid_argument);
  EXPECT_THROW(pool.step(torch::zeros({2, 20})), std::invalid_argument);
  EXPECT_THROW(pool.step(torch::zeros({3, 20}, torch::kInt32)), std::invalid_argument);

  c.actor_layout = ActorLayout::kProprio;
  EnvPool proprio(c);
  EXPECT_EQ(proprio.reset().actor_obs.size(1), 133);
}

TEST(EnvPool, BadConfigNamesTheField) {
  EnvPoolConfig c = small_config(2, 1);
  c.actor_layout = static_cast<ActorLayout>(7);  // "critic" is no actor layout
  try {
    EnvPool pool(c);
    FAIL() << "accepted actor_layout \"critic\"";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "config.actor_layout");
  }
  c = small_config(0, 1);
  try {
    EnvPool pool(c);
    FAIL() << "accepted 0 envs";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "config.num_envs");
  }
  c = small_config(1, 1);
  c.task.object = "anvil";
  try {
    EnvPool pool(c, "config.env");
    FAIL() << "accepted object \"anvil\"";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "config.env.task.object");
  }
}

TEST(EnvPool, OneAndTwoThreadsAreBitIdentical) {
  const Trace one = run(small_config(5, 1), 40);
  const Trace two = run(small_config(5, 2), 40);
  expect_identical(one, two);
  const Trace three = run(small_config(5, 3), 40);
  expect_identical(one, three);
}

TEST(EnvPool, SeedsDecideTheStreams) {
  EnvPoolConfig c = small_config(2, 1);
  const Trace a = run(c, 3);
  c.seed = 12;
  const Trace b = run(c, 3);
  EXPECT_FALSE(torch::equal(a.steps[0].critic_obs, b.steps[0].critic_obs));
  // Envs of one pool differ from each other (per-env seeds).
  EXPECT_FALSE(torch::equal(a.steps[0].critic_obs[0], a.steps[0].critic_obs[1]));
}

TEST(EnvPool, TimeOutsResetAndReportEpisodes) {
  EnvPoolConfig c = small_config(4, 2);
  c.task.episode_length = 5;
  c.task.randomization = RandomizationConfig();
  EnvPool pool(c);
  pool.reset();
  const torch::Tensor zero = torch::zeros({4, 20});
  double ret[4] = {0, 0, 0, 0};
  for (int s = 0; s < 4; ++s) {
    const PoolStep st = pool.step(zero);
    EXPECT_TRUE(st.finished.empty());
    EXPECT_FALSE(st.truncated.any().item<bool>());
    for (int i = 0; i < 4; ++i) ret[i] += st.reward[i].item<float>();
  }
  const PoolStep st = pool.step(zero);
  for (int i = 0; i < 4; ++i) ret[i] += st.reward[i].item<float>();
  EXPECT_TRUE(st.truncated.all().item<bool>());
  EXPECT_FALSE(st.terminated.any().item<bool>());
  ASSERT_EQ(st.finished.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(st.finished[i].env, i);
    EXPECT_EQ(st.finished[i].length, 5);
    EXPECT_TRUE(st.finished[i].truncated);
    EXPECT_NEAR(st.finished[i].ret, ret[i], 1e-3 * std::abs(ret[i]) + 1e-3);
    EXPECT_EQ(pool.env(i).episode_steps(), 0) << "env " << i << " was not reset";
  }
  // The returned observation is the new episode's: previous actions are zero.
  const int off = critic_layout().offset(ObsPart::kActions);
  EXPECT_EQ(st.critic_obs.slice(1, off, off + 20).abs().sum().item<float>(), 0.f);
}

TEST(EnvPool, SuccessCapAndConsecutiveSuccessesMetric) {
  EnvPoolConfig c = small_config(3, 1);
  c.task.randomization = RandomizationConfig();
  c.task.success_tolerance = 3.2;  // every step reaches the goal
  EnvPool pool(c);
  pool.reset();
  const torch::Tensor zero = torch::zeros({3, 20});
  PoolStep st;
  for (int s = 0; s < 5; ++s) st = pool.step(zero);
  EXPECT_TRUE(st.truncated.all().item<bool>());
  ASSERT_EQ(st.finished.size(), 3u);
  for (const auto& e : st.finished) EXPECT_EQ(e.successes, 5);
  EXPECT_NEAR(pool.consecutive_successes(), 0.1 * 5, 1e-12);
  for (int s = 0; s < 5; ++s) st = pool.step(zero);
  EXPECT_NEAR(pool.consecutive_successes(), 0.1 * 5 + 0.9 * 0.5, 1e-12);
}

TEST(EnvPool, ActorNoiseLeavesTheCriticClean) {
  EnvPoolConfig c = small_config(2, 1);
  c.task.randomization = RandomizationConfig();
  EnvPool clean(c);
  const PoolStep a = clean.reset();
  // No noise: the shared joint positions of actor and critic are the same numbers.
  EXPECT_TRUE(torch::equal(a.actor_obs.slice(1, 0, 24), a.critic_obs.slice(1, 0, 24)));
  c.task.randomization.obs_noise_std = 0.01;
  EnvPool noisy(c);
  const PoolStep b = noisy.reset();
  EXPECT_TRUE(torch::equal(a.critic_obs, b.critic_obs));  // same seed, noise-free critic
  const float diff = (b.actor_obs.slice(1, 0, 24) - b.critic_obs.slice(1, 0, 24)).abs().max()
                         .item<float>();
  EXPECT_GT(diff, 0.005f);
  EXPECT_LT(diff, 0.1f);
}

TEST(EnvPool, NumericalFaultResetsOnlyThatEnv) {
  EnvPoolConfig c = small_config(3, 2);
  c.task.episode_length = 600;
  EnvPool faulty(c), reference(c);
  faulty.reset();
  reference.reset();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EnvData& env = faulty.env(1);
  Eigen::VectorXd q = env.world().joint_positions();
  q[3] = nan;
  env.world().set_state(q, env.world().joint_velocities(), env.world().object_position(),
                        env.world().object_rotation(), Eigen::Vector3d::Zero(),
                        Eigen::Vector3d::Zero());
  Rng rng(9);
  for (int s = 0; s < 10; ++s) {
    const torch::Tensor act = random_actions(3, 20, rng);
    const PoolStep f = faulty.step(act);
    const PoolStep r = reference.step(act);
    ASSERT_TRUE(torch::isfinite(f.actor_obs).all().item<bool>()) << "step " << s;
    ASSERT_TRUE(torch::isfinite(f.critic_obs).all().item<bool>()) << "step " << s;
    ASSERT_TRUE(torch::isfinite(f.reward).all().item<bool>()) << "step " << s;
    if (s == 0) {
      EXPECT_TRUE(f.terminated[1].item<bool>());
      ASSERT_EQ(f.finished.size(), 1u);
      EXPECT_TRUE(f.finished[0].fault);
      EXPECT_FALSE(f.finished[0].dropped);
      EXPECT_EQ(f.finished[0].env, 1);
    }
    for (int i : {0, 2}) {
      ASSERT_TRUE(torch::equal(f.critic_obs[i], r.critic_obs[i])) << "env " << i;
      ASSERT_TRUE(torch::equal(f.actor_obs[i], r.actor_obs[i])) << "env " << i;
    }
  }
  EXPECT_EQ(faulty.faults(), 1);
  EXPECT_EQ(reference.faults(), 0);
  EXPECT_TRUE(faulty.env(1).world().joint_positions().allFinite());
}

TEST(EnvPool, TimersSplitThePhysicsAndObservations) {
  EnvPool pool(small_config(2, 1));
  pool.reset();
  pool.reset_timers();
  for (int s = 0; s < 5; ++s) pool.step(torch::zeros({2, 20}));
  const PoolTimers t = pool.timers();
  EXPECT_EQ(t.policy_steps, 10);
  EXPECT_EQ(t.physics_steps, 20);
  EXPECT_GT(t.collision, 0);
  EXPECT_GT(t.solver, 0);
  EXPECT_GT(t.observation, 0);
}

}  // namespace
}  // namespace reorient

namespace reorient {
namespace {

// observe() is what the last step returned when nothing changed, and shows a goal set between
// steps (an interactive session's goal change reaches the policy's next action).
TEST(EnvPool, ObserveRepeatsTheLastStepAndShowsAGoalSetBetweenSteps) {
  EnvPoolConfig c;
  c.num_envs = 2;
  c.seed = 4;
  EnvPool pool(c);
  Rng rng(9);
  pool.reset();
  const PoolStep s = pool.step(random_actions(2, pool.num_actions(), rng));
  ASSERT_TRUE(s.finished.empty());
  const PoolStep o = pool.observe();
  EXPECT_TRUE(torch::equal(o.actor_obs, s.actor_obs));
  EXPECT_TRUE(torch::equal(o.critic_obs, s.critic_obs));
  EXPECT_EQ(o.reward.abs().sum().item<float>(), 0.f);
  EXPECT_FALSE(o.terminated.any().item<bool>());
  EXPECT_FALSE(o.truncated.any().item<bool>());

  // The goal is observed in the hand's frame: two goals set in turn are observed as far apart
  // as they are.
  const int k = pool.actor_layout().offset(ObsPart::kGoalQuat);
  auto observed_goal = [&](const Eigen::Quaterniond& g) {
    pool.env(1).set_goal(g);
    const PoolStep o = pool.observe();
    const auto q = o.actor_obs[1].slice(0, k, k + 4);
    return Eigen::Quaterniond(q[0].item<float>(), q[1].item<float>(), q[2].item<float>(),
                              q[3].item<float>());
  };
  const Eigen::Quaterniond g1(Eigen::AngleAxisd(1.0, Eigen::Vector3d(1, 2, 3).normalized()));
  const Eigen::Quaterniond g2 = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitX())) * g1;
  const Eigen::Quaterniond q1 = observed_goal(g1), q2 = observed_goal(g2);
  EXPECT_NEAR(q1.angularDistance(q2), g1.angularDistance(g2), 1e-4);
  const PoolStep after = pool.observe();
  EXPECT_TRUE(torch::equal(after.actor_obs[0], s.actor_obs[0])) << "env 0 did not change";
  EXPECT_FALSE(torch::equal(after.actor_obs[1], s.actor_obs[1]));
}

}  // namespace
}  // namespace reorient
