// The PPO update (RSL-RL algorithms/ppo.py), in libtorch. The losses and the adaptive
// learning-rate rule are free functions so they can be tested on hand-computed inputs.
//
// Example:
//   learn::Ppo ppo(actor_critic, cfg.algorithm);
//   learn::UpdateStats s = ppo.update(storage, gen);   // after storage.compute_returns(...)
#pragma once

#include <torch/torch.h>

#include <memory>
#include <utility>

#include "engine/learn/ppo_config.h"
#include "engine/learn/ppo_modules.h"
#include "engine/learn/ppo_storage.h"

namespace reorient::learn {

class Collective;  // engine/learn/collective.h

/// Clipped surrogate: mean over rows of max(-A * r, -A * clip(r, 1 - clip, 1 + clip)),
/// r = exp(log_prob - old_log_prob). All (M); returns a scalar.
torch::Tensor surrogate_loss(const torch::Tensor& log_prob, const torch::Tensor& old_log_prob,
                             const torch::Tensor& advantages, double clip);

/// Value loss. Clipped: V_c = V_old + clamp(V - V_old, -clip, clip),
/// mean(max((V - R)^2, (V_c - R)^2)); unclipped: mean((V - R)^2). All (M); scalar.
torch::Tensor value_loss(const torch::Tensor& values, const torch::Tensor& old_values,
                         const torch::Tensor& returns, double clip, bool clipped);

/// The adaptive rule: kl > kl_high * desired -> max(min_lr, lr / factor);
/// 0 < kl < kl_low * desired -> min(max_lr, lr * factor); otherwise lr. (Fixed schedule: lr.)
double adapt_learning_rate(double lr, double kl, const PpoAlgoConfig& cfg);

/// The upper bound of the action std before iteration `iteration` (0-based count of finished
/// iterations) under cfg.std_decay: +inf when off; init_std up to begin; init_std *
/// (final_std / init_std)^((iteration - begin) / (end - begin)) between; final_std after end.
double std_bound(const PolicyNetConfig& cfg, int iteration);

/// Means over all mini-batches of one update, and the lr after it.
struct UpdateStats {
  double surrogate_loss = 0;
  double value_loss = 0;
  double entropy = 0;       ///< mean policy entropy (summed over action dims)
  double kl = 0;            ///< mean KL(old || new) per mini-batch
  /// KL(old || new) of the first mini-batch, before any step of this update: what changed
  /// between collection and update other than the gradient steps (the observation normalisers).
  double kl_start = 0;
  double learning_rate = 0;
  double action_std = 0;    ///< mean std over action dims after the update
  bool finite = true;       ///< false: a loss was NaN/inf; the update stopped before stepping
  double allreduce_s = 0;   ///< data parallel: seconds spent averaging over the ranks
};

class Ppo {
 public:
  Ppo(ActorCritic model, const PpoAlgoConfig& cfg);

  /// num_learning_epochs passes over num_mini_batches mini-batches (one permutation from `gen`
  /// reused for every epoch). Per mini-batch: forward, KL against the stored policy, adaptive lr
  /// (before the step), loss = surrogate + value_coef * value - entropy_coef * entropy, backward,
  /// grad-norm clip (actor and critic separately), Adam step. Stops at the first non-finite
  /// loss without stepping and reports finite = false.
  UpdateStats update(const RolloutStorage& storage, torch::Generator gen);

  /// Data parallel over `c`'s ranks (engine/learn/collective.h): gradients, KL and reported
  /// losses are averaged over the ranks before clipping and stepping. Null or one rank: local.
  void set_collective(std::shared_ptr<Collective> c) { collective_ = std::move(c); }

  double learning_rate() const { return lr_; }
  void set_learning_rate(double lr);
  torch::optim::Adam& optimizer() { return *optimizer_; }
  const PpoAlgoConfig& config() const { return cfg_; }

 private:
  ActorCritic model_;
  PpoAlgoConfig cfg_;
  double lr_;
  std::unique_ptr<torch::optim::Adam> optimizer_;
  std::shared_ptr<Collective> collective_;
};

}  // namespace reorient::learn
