// PPO's networks (RSL-RL modules/): MLP, empirical observation normalisation and the
// asymmetric actor-critic with a state-independent Gaussian policy. B = batch rows, A = actions.
//
// Example:
//   learn::ActorCritic ac(/*actor_dim=*/154, /*critic_dim=*/190, /*num_actions=*/20, cfg.policy);
//   auto [mean, std] = ac->distribution(actor_obs);      // (B, A), (A) -> broadcast (B, A)
//   torch::Tensor v = ac->value(critic_obs);              // (B)
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "engine/learn/ppo_config.h"

namespace reorient::learn {

class Collective;  // engine/learn/collective.h

/// Linear layers with `activation` between them; no activation after the last.
class MlpImpl : public torch::nn::Module {
 public:
  MlpImpl(int in_dim, const std::vector<int>& hidden, int out_dim, Activation activation);
  torch::Tensor forward(const torch::Tensor& x);  ///< (B, in) -> (B, out)

 private:
  torch::nn::Sequential net_;
};
TORCH_MODULE(Mlp);

/// Running mean / variance over every row ever passed to update() (all envs of all steps):
///   count += B; rate = B / count; d = mean_b - mean; mean += rate * d;
///   var += rate * (var_b - var + d * (mean_b - mean_new))      (var_b: biased batch variance)
/// which is the exact count-weighted merge of the two populations' moments.
/// forward(x) = (x - mean) / (std + eps). Buffers are float64 internally so millions of merges
/// do not drift; forward returns float32.
class EmpiricalNormalizationImpl : public torch::nn::Module {
 public:
  explicit EmpiricalNormalizationImpl(int dim, double eps = 1e-2);
  torch::Tensor forward(const torch::Tensor& x);  ///< (B, dim) -> (B, dim)
  void update(const torch::Tensor& x);             ///< (B, dim), merges its statistics
  /// Merges a batch given by its moments: `count` rows of mean `mean_b` and biased variance
  /// `var_b` (both (dim) float64); what update() does with a batch's own moments.
  void merge(double count, const torch::Tensor& mean_b, const torch::Tensor& var_b);
  torch::Tensor mean() const { return mean_; }     ///< (dim) float64
  torch::Tensor var() const { return var_; }       ///< (dim) float64
  double count() const { return count_.item<double>(); }

 private:
  double eps_;
  torch::Tensor mean_, var_, count_;
};
TORCH_MODULE(EmpiricalNormalization);

/// Actor MLP (actor_dim -> A), critic MLP (critic_dim -> 1), a learned state-independent std
/// (parameter "std" in scalar mode, "log_std" in log mode, shape (A)) and one normaliser per input
/// (identity when obs_normalization is off). Normalisers update only through
/// update_normalizers(), called by the runner on every collected step, as RSL-RL does.
class ActorCriticImpl : public torch::nn::Module {
 public:
  ActorCriticImpl(int actor_dim, int critic_dim, int num_actions, const PolicyNetConfig& cfg);

  /// Mean (B, A) and std (B, A) of the Gaussian policy at the (raw) actor observations.
  std::pair<torch::Tensor, torch::Tensor> distribution(const torch::Tensor& actor_obs);
  /// Values (B) at the (raw) critic observations.
  torch::Tensor value(const torch::Tensor& critic_obs);
  /// The deterministic action (the mean), (B, A), without gradient.
  torch::Tensor act_inference(const torch::Tensor& actor_obs);
  /// With a collective of several ranks, every rank merges the moments of all ranks' batches.
  void update_normalizers(const torch::Tensor& actor_obs, const torch::Tensor& critic_obs,
                          Collective* collective = nullptr);

  /// The std (A) currently used (after the floor / exp).
  torch::Tensor action_std() const;
  /// Clamps the learned std parameter so that every action_std() is at most `max_std`
  /// (the std_decay bound; a no-op for +inf).
  void limit_std(double max_std);
  /// Parameters of the actor side (MLP + std) and of the critic (grad-norm clipped separately).
  std::vector<torch::Tensor> actor_parameters() const;
  std::vector<torch::Tensor> critic_parameters() const;

  int actor_dim() const { return actor_dim_; }
  int critic_dim() const { return critic_dim_; }
  int num_actions() const { return num_actions_; }

  /// Sum over action dims of the diagonal-Gaussian log density, (B).
  static torch::Tensor log_prob(const torch::Tensor& mean, const torch::Tensor& std,
                                const torch::Tensor& actions);
  /// Sum over action dims of the diagonal-Gaussian entropy, (B).
  static torch::Tensor entropy(const torch::Tensor& std);
  /// KL(old || new) of diagonal Gaussians summed over action dims, (B).
  static torch::Tensor kl(const torch::Tensor& mean_old, const torch::Tensor& std_old,
                          const torch::Tensor& mean_new, const torch::Tensor& std_new);

 private:
  int actor_dim_, critic_dim_, num_actions_;
  PolicyNetConfig cfg_;
  Mlp actor_{nullptr}, critic_{nullptr};
  EmpiricalNormalization actor_norm_{nullptr}, critic_norm_{nullptr};
  torch::Tensor std_param_;
};
TORCH_MODULE(ActorCritic);

}  // namespace reorient::learn
