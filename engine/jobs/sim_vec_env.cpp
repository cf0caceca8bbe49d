#include "engine/jobs/sim_vec_env.h"

namespace reorient {

SimVecEnv::SimVecEnv(const EnvPoolConfig& config, const std::string& path)
    : pool_(config, path) {}

learn::VecEnvSpec SimVecEnv::spec() const {
  learn::VecEnvSpec s;
  s.num_envs = pool_.num_envs();
  s.num_actions = pool_.num_actions();
  s.actor_dim = pool_.actor_layout().size();
  s.critic_dim = pool_.critic_layout().size();
  s.actor_layout = pool_.actor_layout().name;
  s.critic_layout = pool_.critic_layout().name;
  return s;
}

learn::VecStep SimVecEnv::convert(PoolStep&& s) const {
  learn::VecStep out;
  out.actor_obs = std::move(s.actor_obs);
  out.critic_obs = std::move(s.critic_obs);
  out.reward = std::move(s.reward);
  out.terminated = std::move(s.terminated);
  out.truncated = std::move(s.truncated);
  out.finished = std::move(s.finished);
  return out;
}

learn::VecStep SimVecEnv::reset() { return convert(pool_.reset()); }

learn::VecStep SimVecEnv::step(const torch::Tensor& actions) {
  return convert(pool_.step(actions));
}

}  // namespace reorient
