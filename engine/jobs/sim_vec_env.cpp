#include "engine/jobs/sim_vec_env.h"

namespace reorient {

SimVecEnv::SimVecEnv(const EnvPoolConfig& config, const std::string& path)
    : pool_(config, path) {}

learn::VecEnvSpec pool_spec(const EnvPool& pool) {
  learn::VecEnvSpec s;
  s.num_envs = pool.num_envs();
  s.num_actions = pool.num_actions();
  s.actor_dim = pool.actor_layout().size();
  s.critic_dim = pool.critic_layout().size();
  s.actor_layout = pool.actor_layout().name;
  s.critic_layout = pool.critic_layout().name;
  return s;
}

learn::VecStep to_vec_step(PoolStep&& s) {
  learn::VecStep out;
  out.actor_obs = std::move(s.actor_obs);
  out.critic_obs = std::move(s.critic_obs);
  out.reward = std::move(s.reward);
  out.terminated = std::move(s.terminated);
  out.truncated = std::move(s.truncated);
  out.finished = std::move(s.finished);
  return out;
}

learn::VecEnvSpec SimVecEnv::spec() const { return pool_spec(pool_); }

learn::VecStep SimVecEnv::reset() { return to_vec_step(pool_.reset()); }

learn::VecStep SimVecEnv::observe() { return to_vec_step(pool_.observe()); }

learn::VecStep SimVecEnv::step(const torch::Tensor& actions) {
  return to_vec_step(pool_.step(actions));
}

}  // namespace reorient
