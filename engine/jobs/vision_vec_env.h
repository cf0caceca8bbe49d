// learn::VecEnv of the point-cloud policies: the simulator's EnvPool (the "proprio" actor layout,
// 133) plus, every step, the vision observation of every env (engine/scene/vision_observer.h)
// in VecStep::clouds. The critic reads the privileged 190-dim state. As SimVecEnv, it cannot
// save its state (a resumed run resets the envs).
#pragma once

#include "engine/learn/vec_env.h"
#include "engine/scene/vision_observer.h"
#include "engine/sim/env_pool.h"

namespace reorient {

/// Seconds spent in each part of the steps since the last reset_timers().
struct VisionEnvTimers {
  double physics = 0;  ///< EnvPool::step/reset (actions, physics, proprio, rewards, resets)
  double vision = 0;   ///< the vision observation (sensor, resampling, goal clouds)
  long steps = 0;
};

class VisionVecEnv : public learn::VecEnv {
 public:
  /// `env.actor_layout` must be "proprio" (ConfigError naming `path`.actor_layout);
  /// vision.num_points must be resolved (> 0).
  VisionVecEnv(const EnvPoolConfig& env, const VisionConfig& vision,
               const std::string& path = "config.env",
               const std::string& vision_path = "config.vision");

  learn::VecEnvSpec spec() const override;
  learn::VecStep reset() override;
  /// The current state's observations without stepping (EnvPool::observe).
  learn::VecStep observe();
  learn::VecStep step(const torch::Tensor& actions) override;

  EnvPool& pool() { return pool_; }
  VisionObserver& observer() { return observer_; }
  /// The last observation batch (what the last reset/step returned in VecStep::clouds).
  const VisionBatch& last() const { return last_; }
  VisionEnvTimers timers() const { return timers_; }
  void reset_timers() { timers_ = {}; observer_.reset_timers(); }

 private:
  learn::VecStep finish(PoolStep&& s, double physics_s);
  EnvPool pool_;
  VisionObserver observer_;
  std::vector<const EnvData*> envs_;
  VisionBatch last_;
  VisionEnvTimers timers_;
};

}  // namespace reorient
