#include "engine/jobs/vision_vec_env.h"

#include "engine/core/error.h"
#include "engine/core/timer.h"
#include "engine/jobs/sim_vec_env.h"

namespace reorient {
namespace {

const EnvPoolConfig& checked(const EnvPoolConfig& env, const std::string& path) {
  if (env.actor_layout != ActorLayout::kProprio)
    throw ConfigError(path + ".actor_layout",
                      "the point-cloud policies read the 'proprio' layout, got '" +
                          std::string(enum_name(env.actor_layout)) + "'");
  return env;
}

}  // namespace

VisionVecEnv::VisionVecEnv(const EnvPoolConfig& env, const VisionConfig& vision,
                           const std::string& path, const std::string& vision_path)
    : pool_(checked(env, path), path),
      observer_(pool_.task(), pool_.num_envs(), vision,
                static_cast<std::uint64_t>(env.seed) * 0x9E3779B97F4A7C15ULL + 0x766973ULL,
                vision_path) {
  for (int i = 0; i < pool_.num_envs(); ++i) envs_.push_back(&pool_.env(i));
}

learn::VecEnvSpec VisionVecEnv::spec() const { return pool_spec(pool_); }

learn::VecStep VisionVecEnv::finish(PoolStep&& s, double physics_s) {
  Stopwatch sw;
  // An env rebuilt after a fault is a new EnvData: refresh the pointers.
  for (int i = 0; i < pool_.num_envs(); ++i) envs_[i] = &pool_.env(i);
  last_ = observer_.observe(envs_);
  timers_.vision += sw.seconds();
  timers_.physics += physics_s;
  ++timers_.steps;
  learn::VecStep out = to_vec_step(std::move(s));
  out.clouds.current = last_.current;
  out.clouds.current_mask = last_.current_mask;
  out.clouds.current_centroid = last_.current_centroid;
  out.clouds.goal = last_.goal;
  out.clouds.goal_centroid = last_.goal_centroid;
  out.clouds.goal_version = last_.goal_version;
  return out;
}

learn::VecStep VisionVecEnv::reset() {
  Stopwatch sw;
  PoolStep s = pool_.reset();
  return finish(std::move(s), sw.seconds());
}

learn::VecStep VisionVecEnv::observe() {
  Stopwatch sw;
  PoolStep s = pool_.observe();
  return finish(std::move(s), sw.seconds());
}

learn::VecStep VisionVecEnv::step(const torch::Tensor& actions) {
  Stopwatch sw;
  PoolStep s = pool_.step(actions);
  return finish(std::move(s), sw.seconds());
}

}  // namespace reorient
