// learn::VecEnv over the simulator's EnvPool (engine/sim/env_pool.h): what PPO and the policy
// jobs step. Shapes: actions (E, 20); actor_obs (E, 154 | 133) per config.actor_layout;
// critic_obs (E, 190); reward (E) float32; terminated / truncated (E) bool.
// VecStep::finished is the pool's FinishedEpisode records (engine/core/episode.h), in env order.
// No ResumableEnv: Bullet's contact caches are not serialised, so a resumed PPO run resets the
// envs.
#pragma once

#include <memory>

#include "engine/learn/vec_env.h"
#include "engine/sim/env_pool.h"

namespace reorient {

/// The spec of a pool's envs (actor layout as configured, the 190-dim critic).
learn::VecEnvSpec pool_spec(const EnvPool& pool);
/// A pool step as a VecStep (tensors moved; VecStep::clouds left empty).
learn::VecStep to_vec_step(PoolStep&& step);

class SimVecEnv : public learn::VecEnv {
 public:
  /// Throws ConfigError naming the field under `path`.
  explicit SimVecEnv(const EnvPoolConfig& config, const std::string& path = "config");

  learn::VecEnvSpec spec() const override;
  learn::VecStep reset() override;
  /// The current state's observations without stepping (EnvPool::observe).
  learn::VecStep observe();
  learn::VecStep step(const torch::Tensor& actions) override;

  EnvPool& pool() { return pool_; }
  const EnvPool& pool() const { return pool_; }

 private:
  EnvPool pool_;
};

}  // namespace reorient
