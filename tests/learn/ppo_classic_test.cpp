// PPO's regression test: the small preset must solve the 2-D point-mass reach (classic_control.h)
// within a fixed budget at a fixed seed. "Solved" is measured against two references on the
// same evaluation episodes: doing nothing (zero force) and a tuned PD controller
// (classic_control_test checks it reaches >= 30/32 goals). PPO must close at least 85 % of the
// return gap between the two and reach the goal radius in at least 75 % of the episodes.
#include <gtest/gtest.h>

#include <chrono>

#include "engine/learn/classic_control.h"
#include "engine/learn/ppo_runner.h"

namespace reorient::learn {
namespace {

struct EvalResult {
  double mean_return = 0, success_rate = 0;
};

template <class Policy>
EvalResult evaluate(Policy policy) {
  PointReachConfig c;
  c.num_envs = 128;
  c.seed = 2024;  // evaluation episodes differ from the training ones
  PointReachEnv env(c);
  auto s = env.reset();
  EvalResult r;
  int n = 0;
  for (int t = 0; t < c.episode_steps; ++t) {
    s = env.step(policy(s.actor_obs));
    for (const auto& f : s.finished) {
      r.mean_return += f.ret;
      r.success_rate += f.success();
      ++n;
    }
  }
  EXPECT_GE(n, c.num_envs);
  r.mean_return /= n;
  r.success_rate /= n;
  return r;
}

TEST(PpoClassic, SmallPresetSolvesPointReach) {
  const auto t0 = std::chrono::steady_clock::now();
  PointReachConfig env_cfg;
  env_cfg.num_envs = 64;
  env_cfg.seed = 7;
  PointReachEnv env(env_cfg);
  IdentityActorInput input(env.spec());
  PpoConfig cfg = ppo_preset("small");
  cfg.runner.iterations = 60;  // 60 x 64 envs x 32 steps = 122,880 env steps
  cfg.runner.seed = 1;
  PpoRunner runner(env, input, cfg);
  for (int i = 0; i < cfg.runner.iterations; ++i) runner.iterate();
  const double train_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  auto model = runner.model();
  const auto ppo = evaluate([&](const torch::Tensor& o) { return model->act_inference(o); });
  const auto zero = evaluate([](const torch::Tensor& o) { return torch::zeros({o.size(0), 2}); });
  const auto pd =
      evaluate([](const torch::Tensor& o) { return PointReachEnv::pd_action(o, 3, 1); });
  std::printf("train %.1f s; mean return: PPO %.2f, zero %.2f, PD %.2f; success: PPO %.2f, "
              "PD %.2f\n",
              train_s, ppo.mean_return, zero.mean_return, pd.mean_return, ppo.success_rate,
              pd.success_rate);
  EXPECT_GE(ppo.mean_return, zero.mean_return + 0.85 * (pd.mean_return - zero.mean_return));
  EXPECT_GE(ppo.success_rate, 0.75);
}

}  // namespace
}  // namespace reorient::learn
