#include "engine/jobs/vision_vec_env.h"

#include "engine/core/error.h"
#include "engine/core/timer.h"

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

learn::VecEnvSpec VisionVecEnv::spec() const {
  learn::VecEnvSpec s;
  s.num_envs = pool_.num_envs();
  s.num_actions = pool_.num_actions();
  s.actor_dim = pool_.actor_layout().size();
  s.critic_dim = pool_.critic_layout().size();
  s.actor_layout = pool_.actor_layout().name;
  s.critic_layout = pool_.critic_layout().name;
  return s;
}

learn::VecStep VisionVecEnv::finish(PoolStep&& s, double physics_s) {
  Stopwatch sw;
  // An env rebuilt after a fault is a new EnvData: refresh the pointers.
  for (int i = 0; i < pool_.num_envs(); ++i) envs_[i] = &pool_.env(i);
  last_ = observer_.observe(envs_);
  timers_.vision += sw.seconds();
  timers_.physics += physics_s;
  ++timers_.steps;
  learn::VecStep out;
  out.actor_obs = std::move(s.actor_obs);
  out.critic_obs = std::move(s.critic_obs);
  out.reward = std::move(s.reward);
  out.terminated = std::move(s.terminated);
  out.truncated = std::move(s.truncated);
  out.finished = std::move(s.finished);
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

learn::VecStep VisionVecEnv::step(const torch::Tensor& actions) {
  Stopwatch sw;
  PoolStep s = pool_.step(actions);
  return finish(std::move(s), sw.seconds());
}

}  // namespace reorient
