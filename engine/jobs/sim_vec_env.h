// learn::VecEnv over the simulator's EnvPool (engine/sim/env_pool.h): what PPO and the policy
// jobs step. Shapes: actions (E, 20); actor_obs (E, 154 | 133) per config.actor_layout;
// critic_obs (E, 190); reward (E) float32; terminated / truncated (E) bool.
//
// VecStep::finished holds one object per ended episode, in env order (the order of the done
// flags): {"return", "length", "successes", "success" (at least one goal reached: the runner
// logs its rate as success_rate), "consecutive_successes" (the pool's running metric after this
// step), "dropped", "rot_dist" (rad from the goal of the episode's last step: within the
// success tolerance when the episode ended on a success), "fault"}. No ResumableEnv: Bullet's
// contact caches are not serialised, so a resumed PPO run resets the envs.
#pragma once

#include <memory>

#include "engine/learn/vec_env.h"
#include "engine/sim/env_pool.h"

namespace reorient {

class SimVecEnv : public learn::VecEnv {
 public:
  /// Throws ConfigError naming the field under `path`.
  explicit SimVecEnv(const EnvPoolConfig& config, const std::string& path = "config");

  learn::VecEnvSpec spec() const override;
  learn::VecStep reset() override;
  learn::VecStep step(const torch::Tensor& actions) override;

  EnvPool& pool() { return pool_; }
  const EnvPool& pool() const { return pool_; }

 private:
  learn::VecStep convert(PoolStep&& s) const;
  EnvPool pool_;
};

/// The logging record of one finished episode (the keys above).
json episode_json(const FinishedEpisode& e, double consecutive_successes);

}  // namespace reorient
