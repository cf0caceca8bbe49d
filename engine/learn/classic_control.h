// A classic control task for PPO's regression test: a 2-D point mass that must reach a goal.
// Vectorised (E envs), seeded (one Rng stream per env), episodes end by time-out (truncated) or
// by leaving the arena (terminated), so both bootstrapping paths of PPO are exercised.
//
// Dynamics (per step, dt): v += dt * (force_gain * clip(a, -1, 1) - damping * v); p += dt * v.
// Start p and goal g uniform in [-1, 1]^2, v = 0. Reward r = 1 - |p - g| / reward_scale (at most
// 1, reached at the goal) minus action_cost * |a|^2; leaving |p|_inf > arena_half terminates.
// Success: |p - g| < success_radius when the episode times out.
// Asymmetric: the actor sees [g - p, v] (4); the critic sees [p, v, g, g - p, t / T] (9).
//
// Example:
//   learn::PointReachConfig c; c.num_envs = 64; c.seed = 3;
//   learn::PointReachEnv env(c);
//   learn::VecStep s = env.reset();
//   s = env.step(torch::zeros({64, 2}));
#pragma once

#include <cstdint>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/rng.h"
#include "engine/learn/ppo_runner.h"
#include "engine/learn/vec_env.h"

namespace reorient::learn {

struct PointReachConfig {
  int num_envs = 64;
  int episode_steps = 100;
  double dt = 0.05;
  double force_gain = 4.0;
  double damping = 1.0;
  double arena_half = 1.5;
  double reward_scale = 2.0;
  double action_cost = 0.01;
  double success_radius = 0.1;
  std::uint64_t seed = 1;

  template <class V>
  void visit(V& v) {
    v("num_envs", num_envs, "parallel environments", Rule().ge(1));
    v("episode_steps", episode_steps, "time-out (steps)", Rule().ge(1));
    v("dt", dt, "integration step (s)", Rule().gt(0));
    v("force_gain", force_gain, "acceleration per unit action", Rule().gt(0));
    v("damping", damping, "velocity damping (1/s)", Rule().ge(0));
    v("arena_half", arena_half, "half-width of the arena; leaving it terminates", Rule().gt(1));
    v("reward_scale", reward_scale, "distance at which the distance reward reaches 0",
      Rule().gt(0));
    v("action_cost", action_cost, "weight of |a|^2 in the reward", Rule().ge(0));
    v("success_radius", success_radius, "goal radius counted as success", Rule().gt(0));
    v("seed", seed, "seed of the per-env streams");
  }
};

class PointReachEnv : public VecEnv, public ResumableEnv {
 public:
  explicit PointReachEnv(const PointReachConfig& cfg);
  VecEnvSpec spec() const override;
  VecStep reset() override;
  VecStep step(const torch::Tensor& actions) override;  ///< actions (E, 2)
  json save_state() const override;
  void load_state(const json& state) override;

  /// A hand-written PD controller a = clip(kp (g - p) - kd v): the reference the test compares
  /// PPO against. (E, 2) from the actor observations (E, 4).
  static torch::Tensor pd_action(const torch::Tensor& actor_obs, double kp, double kd);

 private:
  void reset_env(int e);
  VecStep observe() const;

  PointReachConfig cfg_;
  std::vector<Rng> rng_;
  std::vector<double> px_, py_, vx_, vy_, gx_, gy_, ret_;
  std::vector<int> t_;
};

}  // namespace reorient::learn
