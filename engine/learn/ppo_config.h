// PPO configuration (RSL-RL's PPO): every number of the policy networks, the update and the
// runner. Presets (engine/core/preset.h): ppo_preset(Preset::kPaper) is the paper's appendix
// ("Policy and Baseline Architecture Details"), ppo_preset(Preset::kSmall) a 2-core variant.
//
// Example:
//   learn::PpoConfig cfg = learn::ppo_preset("small");
//   cfg.runner.iterations = 50;
//   auto parsed = config::parse<learn::PpoConfig>(config::to_json(cfg), "config.ppo");
#pragma once

#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/preset.h"

namespace reorient::learn {

/// Hidden-layer activation of the actor and critic MLPs.
enum class Activation { kElu, kRelu, kTanh };
REORIENT_ENUM_NAMES(Activation, {Activation::kElu, "elu"}, {Activation::kRelu, "relu"},
                    {Activation::kTanh, "tanh"})

/// How the state-independent action std is parameterised (PolicyNetConfig::std_type).
enum class StdType { kScalar, kLog };
REORIENT_ENUM_NAMES(StdType, {StdType::kScalar, "scalar"}, {StdType::kLog, "log"})

/// Learning-rate schedule of the PPO update.
enum class LrSchedule { kAdaptive, kFixed };
REORIENT_ENUM_NAMES(LrSchedule, {LrSchedule::kAdaptive, "adaptive"}, {LrSchedule::kFixed, "fixed"})

/// An upper bound on the learned action std that falls log-linearly from init_std at iteration
/// `begin` to `final_std` at iteration `end` and stays there (PolicyNetConfig::std_decay; the
/// bound is std_bound() in ppo.h). Off by default (final_std = 0): RSL-RL learns the std freely.
/// Why: a policy can learn to reach its goal through its exploration noise, so that its mean
/// action, which the protocol evaluates, stalls; bounding the noise makes the mean do the work.
struct StdDecayConfig {
  double final_std = 0;  ///< 0: no bound
  int begin = 0;         ///< iteration at which the bound starts falling from init_std
  int end = 0;           ///< iteration at which it reaches final_std

  template <class V>
  void visit(V& v) {
    v("final_std", final_std, "action std bound after the decay (0: no bound)", Rule().ge(0));
    v("begin", begin, "iteration the decay starts", Rule().ge(0));
    v("end", end, "iteration the decay reaches final_std", Rule().ge(0));
  }
  void validate(const std::string& path) const {
    if (final_std > 0 && end <= begin)
      throw ConfigError(path + ".end", "must be after begin (" + std::to_string(begin) +
                                           ") when final_std is set");
  }
};

/// Actor and critic MLPs and the Gaussian policy head.
struct PolicyNetConfig {
  std::vector<int> actor_hidden = {1024, 512, 256, 128};
  std::vector<int> critic_hidden = {1024, 512, 256, 128};
  Activation activation = Activation::kElu;
  /// Initial action standard deviation (state-independent, one per action dimension).
  double init_std = 1.0;
  /// "scalar": the std itself is the learnable parameter (RSL-RL's default std_type);
  /// "log": log-std is learned (std = exp(param)).
  StdType std_type = StdType::kScalar;
  /// Floor of the std in "scalar" mode (RSL-RL's std_range lower bound): keeps it positive.
  double min_std = 1e-6;
  /// Optional falling upper bound of the std (off by default).
  StdDecayConfig std_decay;
  /// Empirical observation normalisation of actor and critic inputs (RSL-RL
  /// EmpiricalNormalization, statistics over the whole env batch).
  bool obs_normalization = true;

  template <class V>
  void visit(V& v) {
    v("actor_hidden", actor_hidden, "actor MLP hidden widths", Rule().non_empty().gt(0));
    v("critic_hidden", critic_hidden, "critic MLP hidden widths", Rule().non_empty().gt(0));
    v("activation", activation, "hidden activation");
    v("init_std", init_std, "initial action std", Rule().gt(0));
    v("std_type", std_type, "learned std parameterisation");
    v("min_std", min_std, "lower clamp of the action std", Rule().gt(0));
    v("std_decay", std_decay, "falling upper bound of the action std");
    v("obs_normalization", obs_normalization, "running mean/var normalisation of observations");
  }
  void validate(const std::string& path) const {
    if (min_std >= init_std)
      throw ConfigError(path + ".min_std", "must be below init_std (" +
                                               config::detail::format_number(init_std) + ")");
    if (std_decay.final_std > 0 && std_decay.final_std <= min_std)
      throw ConfigError(path + ".std_decay.final_std",
                        "must be above min_std (" + config::detail::format_number(min_std) + ")");
    if (std_decay.final_std > init_std)
      throw ConfigError(path + ".std_decay.final_std",
                        "must not exceed init_std (" + config::detail::format_number(init_std) +
                            "): the bound only falls");
  }
};

/// The PPO update.
struct PpoAlgoConfig {
  double gamma = 0.99;
  double lam = 0.95;
  double clip_param = 0.2;
  bool use_clipped_value_loss = true;
  double value_loss_coef = 1.0;
  double entropy_coef = 0.005;
  int num_learning_epochs = 5;
  int num_mini_batches = 4;
  double learning_rate = 5e-4;
  LrSchedule schedule = LrSchedule::kAdaptive;
  double desired_kl = 0.016;
  /// Adaptive rule: lr /= lr_factor when KL > kl_high * desired_kl, lr *= lr_factor when
  /// 0 < KL < kl_low * desired_kl; lr stays in [min_lr, max_lr].
  double kl_high = 2.0;
  double kl_low = 0.5;
  double lr_factor = 1.5;
  double min_lr = 1e-5;
  double max_lr = 1e-2;
  double max_grad_norm = 1.0;
  /// Advantages normalised over the whole rollout (RSL-RL default) or per mini-batch.
  bool normalize_advantage_per_mini_batch = false;

  template <class V>
  void visit(V& v) {
    v("gamma", gamma, "discount", Rule().gt(0).le(1));
    v("lam", lam, "GAE lambda", Rule().ge(0).le(1));
    v("clip_param", clip_param, "surrogate (and value) clip range", Rule().gt(0).lt(1));
    v("use_clipped_value_loss", use_clipped_value_loss, "clip the value update like the policy");
    v("value_loss_coef", value_loss_coef, "value loss weight", Rule().ge(0));
    v("entropy_coef", entropy_coef, "entropy bonus weight", Rule().ge(0));
    v("num_learning_epochs", num_learning_epochs, "passes over each rollout", Rule().ge(1));
    v("num_mini_batches", num_mini_batches, "mini-batches per pass", Rule().ge(1));
    v("learning_rate", learning_rate, "initial Adam learning rate", Rule().gt(0));
    v("schedule", schedule, "learning-rate schedule");
    v("desired_kl", desired_kl, "target KL of the adaptive schedule", Rule().gt(0));
    v("kl_high", kl_high, "decrease lr above kl_high * desired_kl", Rule().gt(1));
    v("kl_low", kl_low, "increase lr below kl_low * desired_kl", Rule().gt(0).lt(1));
    v("lr_factor", lr_factor, "multiplicative lr step of the adaptive rule", Rule().gt(1));
    v("min_lr", min_lr, "lower bound of the adaptive lr", Rule().gt(0));
    v("max_lr", max_lr, "upper bound of the adaptive lr", Rule().gt(0));
    v("max_grad_norm", max_grad_norm, "gradient-norm clip (actor and critic separately)",
      Rule().gt(0));
    v("normalize_advantage_per_mini_batch", normalize_advantage_per_mini_batch,
      "normalise advantages per mini-batch instead of per rollout");
  }
  void validate(const std::string& path) const {
    if (min_lr > max_lr)
      throw ConfigError(path + ".min_lr", "must not exceed max_lr (" +
                                              config::detail::format_number(max_lr) + ")");
    if (schedule == LrSchedule::kAdaptive && (learning_rate < min_lr || learning_rate > max_lr))
      throw ConfigError(path + ".learning_rate",
                        "must lie in [min_lr, max_lr] = [" + config::detail::format_number(min_lr) +
                            ", " + config::detail::format_number(max_lr) +
                            "] with the adaptive schedule");
  }
};

/// The collect -> update loop.
struct PpoRunnerConfig {
  int num_steps_per_env = 64;
  int iterations = 3500;
  int save_interval = 50;   ///< checkpoint every N iterations (and at the end / on stop)
  int log_interval = 1;     ///< metrics every N iterations
  std::uint64_t seed = 42;  ///< network init, action sampling and mini-batch permutations

  template <class V>
  void visit(V& v) {
    v("num_steps_per_env", num_steps_per_env, "rollout length per env and iteration",
      Rule().ge(1));
    v("iterations", iterations, "PPO iterations (collect + update)", Rule().ge(1));
    v("save_interval", save_interval, "checkpoint every N iterations", Rule().ge(1));
    v("log_interval", log_interval, "metrics every N iterations", Rule().ge(1));
    v("seed", seed, "seed of init, sampling and mini-batching");
  }
};

struct PpoConfig {
  PolicyNetConfig policy;
  PpoAlgoConfig algorithm;
  PpoRunnerConfig runner;

  template <class V>
  void visit(V& v) {
    v("policy", policy, "actor / critic networks");
    v("algorithm", algorithm, "the PPO update");
    v("runner", runner, "collection and iteration loop");
  }
};

/// The presets (engine/core/preset.h): paper (the defaults above) and small (2-core: hidden
/// (128, 128), 32 steps per env, 300 iterations, otherwise the paper's update).
PpoConfig ppo_preset(Preset preset);
/// The same by name; throws ConfigError("preset", ...) for another name.
PpoConfig ppo_preset(const std::string& name);

}  // namespace reorient::learn
