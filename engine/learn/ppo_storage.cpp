#include "engine/learn/ppo_storage.h"

#include <algorithm>
#include <cmath>

#include "engine/core/error.h"
#include "engine/learn/collective.h"

namespace reorient::learn {

torch::Tensor bootstrap_time_outs(const torch::Tensor& rewards, const torch::Tensor& values,
                                  const torch::Tensor& truncated, double gamma) {
  return rewards.to(torch::kFloat32) + gamma * values * truncated.to(torch::kFloat32);
}

RolloutStorage::RolloutStorage(int num_steps, int num_envs, int actor_dim, int critic_dim,
                               int num_actions)
    : num_steps_(num_steps), num_envs_(num_envs) {
  REORIENT_CHECK(num_steps > 0 && num_envs > 0, "storage needs steps and envs");
  const long T = num_steps, E = num_envs;
  actor_obs_ = torch::zeros({T, E, actor_dim});
  critic_obs_ = torch::zeros({T, E, critic_dim});
  actions_ = torch::zeros({T, E, num_actions});
  mean_ = torch::zeros({T, E, num_actions});
  std_ = torch::zeros({T, E, num_actions});
  rewards_ = torch::zeros({T, E});
  dones_ = torch::zeros({T, E});
  values_ = torch::zeros({T, E});
  log_probs_ = torch::zeros({T, E});
  returns_ = torch::zeros({T, E});
  advantages_ = torch::zeros({T, E});
}

void RolloutStorage::add(const Transition& t) {
  REORIENT_CHECK(step_ < num_steps_, "rollout storage overflow: clear() before adding");
  torch::NoGradGuard no_grad;
  actor_obs_[step_].copy_(t.actor_obs);
  critic_obs_[step_].copy_(t.critic_obs);
  actions_[step_].copy_(t.actions);
  rewards_[step_].copy_(t.rewards);
  dones_[step_].copy_(t.dones);
  values_[step_].copy_(t.values);
  log_probs_[step_].copy_(t.log_probs);
  mean_[step_].copy_(t.mean);
  std_[step_].copy_(t.std);
  ++step_;
}

void RolloutStorage::compute_returns(const torch::Tensor& last_values, double gamma, double lam,
                                     bool normalize_advantages, Collective* collective) {
  REORIENT_CHECK(step_ == num_steps_, "compute_returns on an incomplete rollout");
  torch::NoGradGuard no_grad;
  auto adv = torch::zeros({num_envs_});
  for (int t = num_steps_ - 1; t >= 0; --t) {
    const auto next_values =
        t == num_steps_ - 1 ? last_values.reshape({num_envs_}) : values_[t + 1];
    const auto nonterminal = 1.0 - dones_[t];
    const auto delta = rewards_[t] + gamma * nonterminal * next_values - values_[t];
    adv = delta + gamma * lam * nonterminal * adv;
    advantages_[t].copy_(adv);
  }
  returns_.copy_(advantages_ + values_);
  if (!normalize_advantages) return;
  if (!collective || collective->world() == 1) {
    advantages_.copy_((advantages_ - advantages_.mean()) / (advantages_.std() + 1e-8));
    return;
  }
  // The union's mean and (unbiased) std over all ranks' advantages.
  const auto a = advantages_.to(torch::kFloat64);
  torch::Tensor m = torch::stack({torch::full({}, static_cast<double>(a.numel()), torch::kFloat64),
                                  a.sum(), a.pow(2).sum()});
  collective->all_reduce_sum(m);
  const double n = m[0].item<double>(), mean = m[1].item<double>() / n;
  const double var = std::max(0.0, (m[2].item<double>() - n * mean * mean) / std::max(1.0, n - 1));
  advantages_.copy_((advantages_ - mean) / (std::sqrt(var) + 1e-8));
}

std::vector<torch::Tensor> RolloutStorage::mini_batch_indices(int num_mini_batches,
                                                              torch::Generator gen) const {
  const long n = static_cast<long>(num_steps_) * num_envs_;
  const long size = n / num_mini_batches;
  REORIENT_CHECK(size > 0, "more mini-batches than samples");
  const auto perm = torch::randperm(n, gen, torch::kLong);
  std::vector<torch::Tensor> out;
  for (int i = 0; i < num_mini_batches; ++i) out.push_back(perm.slice(0, i * size, (i + 1) * size));
  return out;
}

MiniBatch RolloutStorage::gather(const torch::Tensor& idx) const {
  const long n = static_cast<long>(num_steps_) * num_envs_;
  auto rows = [&](const torch::Tensor& x) {
    const auto flat = x.dim() == 2 ? x.reshape({n}) : x.reshape({n, x.size(2)});
    return flat.index_select(0, idx);
  };
  return {rows(actor_obs_), rows(critic_obs_), rows(actions_),  rows(values_), rows(returns_),
          rows(advantages_), rows(log_probs_), rows(mean_), rows(std_)};
}

}  // namespace reorient::learn
