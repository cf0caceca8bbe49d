#include "engine/learn/ppo.h"

#include <ATen/Parallel.h>
#include <ATen/ThreadLocalState.h>

#include <algorithm>
#include <cstdint>
#include <cmath>
#include <limits>

#include "engine/core/error.h"
#include "engine/core/timer.h"
#include "engine/learn/collective.h"
#include "engine/learn/schedule.h"

namespace reorient::learn {

PpoConfig ppo_preset(Preset preset) {
  PpoConfig c;
  if (preset == Preset::kPaper) return c;
  c.policy.actor_hidden = {128, 128};  // small
  c.policy.critic_hidden = {128, 128};
  c.runner.num_steps_per_env = 32;
  c.runner.iterations = 300;
  c.runner.save_interval = 25;
  return c;
}

PpoConfig ppo_preset(const std::string& name) { return ppo_preset(parse_enum<Preset>(name, "preset")); }

torch::Tensor surrogate_loss(const torch::Tensor& log_prob, const torch::Tensor& old_log_prob,
                             const torch::Tensor& advantages, double clip) {
  const auto ratio = (log_prob - old_log_prob).exp();
  const auto unclipped = -advantages * ratio;
  const auto clipped = -advantages * ratio.clamp(1.0 - clip, 1.0 + clip);
  return torch::max(unclipped, clipped).mean();
}

torch::Tensor value_loss(const torch::Tensor& values, const torch::Tensor& old_values,
                         const torch::Tensor& returns, double clip, bool clipped) {
  if (!clipped) return (returns - values).pow(2).mean();
  const auto v_clipped = old_values + (values - old_values).clamp(-clip, clip);
  return torch::max((values - returns).pow(2), (v_clipped - returns).pow(2)).mean();
}

double std_bound(const PolicyNetConfig& cfg, int iteration) {
  const auto& d = cfg.std_decay;
  if (d.final_std <= 0) return std::numeric_limits<double>::infinity();
  if (iteration <= d.begin) return cfg.init_std;
  if (iteration >= d.end) return d.final_std;
  const double f = static_cast<double>(iteration - d.begin) / (d.end - d.begin);
  return cfg.init_std * std::pow(d.final_std / cfg.init_std, f);
}

double adapt_learning_rate(double lr, double kl, const PpoAlgoConfig& cfg) {
  if (cfg.schedule != LrSchedule::kAdaptive) return lr;
  if (kl > cfg.kl_high * cfg.desired_kl) return std::max(cfg.min_lr, lr / cfg.lr_factor);
  if (kl > 0.0 && kl < cfg.kl_low * cfg.desired_kl) return std::min(cfg.max_lr, lr * cfg.lr_factor);
  return lr;
}

Ppo::Ppo(ActorCritic model, const PpoAlgoConfig& cfg)
    : model_(std::move(model)), cfg_(cfg), lr_(cfg.learning_rate) {
  optimizer_ = std::make_unique<torch::optim::Adam>(model_->parameters(),
                                                    torch::optim::AdamOptions(lr_));
}

void Ppo::set_learning_rate(double lr) {
  lr_ = lr;
  learn::set_learning_rate(*optimizer_, lr);  // the free function (the member hides it)
}

UpdateStats Ppo::update(const RolloutStorage& storage, torch::Generator gen) {
  UpdateStats s;
  const auto indices = storage.mini_batch_indices(cfg_.num_mini_batches, gen);
  const auto actor_params = model_->actor_parameters();
  const auto critic_params = model_->critic_parameters();
  const bool distributed = collective_ && collective_->world() > 1;
  int n = 0;
  for (int epoch = 0; epoch < cfg_.num_learning_epochs; ++epoch) {
    for (const auto& idx : indices) {
      const MiniBatch mb = storage.gather(idx);
      // The actor's and the critic's losses touch disjoint parameters (the loss is their sum),
      // so each half runs its forward, backward and gradient clipping on its own thread when
      // torch has two; inside the parallel region every ATen op runs serially, so the result
      // is the same at one thread or two. The learning rate is adapted from the KL before the
      // step, as in one pass.
      optimizer_->zero_grad();
      const at::ThreadLocalState caller;  // grad mode etc. for the worker threads
      double kl = 0.0, surr_v = 0.0, vloss_v = 0.0, entropy_v = 0.0;
      auto actor_half = [&] {
        auto [mean, std] = model_->distribution(mb.actor_obs);
        const auto log_prob = ActorCriticImpl::log_prob(mean, std, mb.actions);
        const auto entropy = ActorCriticImpl::entropy(std).mean();
        {
          torch::NoGradGuard no_grad;
          kl = ActorCriticImpl::kl(mb.old_mean, mb.old_std, mean, std).mean().item<double>();
        }
        auto adv = mb.advantages;
        if (cfg_.normalize_advantage_per_mini_batch)
          adv = (adv - adv.mean()) / (adv.std() + 1e-8);
        const auto surr = surrogate_loss(log_prob, mb.old_log_probs, adv, cfg_.clip_param);
        const auto loss = surr - cfg_.entropy_coef * entropy;
        surr_v = surr.item<double>();
        entropy_v = entropy.item<double>();
        loss.backward();
        if (!distributed) torch::nn::utils::clip_grad_norm_(actor_params, cfg_.max_grad_norm);
      };
      auto critic_half = [&] {
        const auto values = model_->value(mb.critic_obs);
        const auto vloss = value_loss(values, mb.old_values, mb.returns, cfg_.clip_param,
                                      cfg_.use_clipped_value_loss);
        vloss_v = vloss.item<double>();
        (cfg_.value_loss_coef * vloss).backward();
        if (!distributed) torch::nn::utils::clip_grad_norm_(critic_params, cfg_.max_grad_norm);
      };
      at::parallel_for(0, 2, 1, [&](std::int64_t b, std::int64_t e) {
        const at::ThreadLocalStateGuard same_state(caller);
        for (std::int64_t half = b; half < e; ++half) half == 0 ? actor_half() : critic_half();
      });
      if (distributed) {
        // Data parallel: every rank steps on the mean of the ranks' gradients (each rank's
        // mini-batch is one shard of the union's), clipped after averaging as one rank's would
        // be, and adapts its rate from the mean KL; the reported losses are means too.
        const Stopwatch reduce;
        std::vector<torch::Tensor> grads;
        for (const auto& p : model_->parameters()) grads.push_back(p.grad());
        collective_->average(grads);
        torch::Tensor figures = torch::tensor({kl, surr_v, vloss_v, entropy_v}, torch::kFloat64);
        collective_->average({figures});
        kl = figures[0].item<double>(), surr_v = figures[1].item<double>();
        vloss_v = figures[2].item<double>(), entropy_v = figures[3].item<double>();
        s.allreduce_s += reduce.seconds();
        torch::nn::utils::clip_grad_norm_(actor_params, cfg_.max_grad_norm);
        torch::nn::utils::clip_grad_norm_(critic_params, cfg_.max_grad_norm);
      }
      if (n == 0) s.kl_start = kl;
      if (cfg_.schedule == LrSchedule::kAdaptive)
        set_learning_rate(adapt_learning_rate(lr_, kl, cfg_));
      const double loss_v = surr_v + cfg_.value_loss_coef * vloss_v - cfg_.entropy_coef * entropy_v;
      if (!std::isfinite(loss_v) || !std::isfinite(kl)) {
        s.finite = false;
        break;
      }
      // Adam's per-tensor ops are each too small to share between threads (ATen would split
      // the larger ones and wake a thread per op, 4x slower measured): one thread runs the step
      // inside a parallel region, so its ops run serially.
      at::parallel_for(0, 2, 1, [&](std::int64_t b, std::int64_t) {
        const at::ThreadLocalStateGuard same_state(caller);
        if (b == 0) optimizer_->step();
      });

      s.surrogate_loss += surr_v;
      s.value_loss += vloss_v;
      s.entropy += entropy_v;
      s.kl += kl;
      ++n;
    }
    if (!s.finite) break;
  }
  if (n > 0) {
    s.surrogate_loss /= n;
    s.value_loss /= n;
    s.entropy /= n;
    s.kl /= n;
  }
  s.learning_rate = lr_;
  s.action_std = model_->action_std().mean().item<double>();
  return s;
}

}  // namespace reorient::learn
