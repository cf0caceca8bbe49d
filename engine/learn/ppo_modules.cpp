#include "engine/learn/ppo_modules.h"

#include "engine/learn/collective.h"

#include <cmath>

#include "engine/core/error.h"
#include "engine/core/numbers.h"

namespace reorient::learn {

MlpImpl::MlpImpl(int in_dim, const std::vector<int>& hidden, int out_dim,
                 Activation activation) {
  REORIENT_CHECK(in_dim > 0 && out_dim > 0, "MLP dims must be positive");
  int prev = in_dim;
  for (int h : hidden) {
    net_->push_back(torch::nn::Linear(prev, h));
    switch (activation) {
      case Activation::kElu: net_->push_back(torch::nn::ELU()); break;
      case Activation::kRelu: net_->push_back(torch::nn::ReLU()); break;
      case Activation::kTanh: net_->push_back(torch::nn::Tanh()); break;
      default: REORIENT_CHECK(false, std::string("unknown activation ") + enum_name(activation));
    }
    prev = h;
  }
  net_->push_back(torch::nn::Linear(prev, out_dim));
  register_module("net", net_);
}

torch::Tensor MlpImpl::forward(const torch::Tensor& x) { return net_->forward(x); }

EmpiricalNormalizationImpl::EmpiricalNormalizationImpl(int dim, double eps) : eps_(eps) {
  mean_ = register_buffer("mean", torch::zeros({dim}, torch::kFloat64));
  var_ = register_buffer("var", torch::ones({dim}, torch::kFloat64));
  count_ = register_buffer("count", torch::zeros({}, torch::kFloat64));
}

torch::Tensor EmpiricalNormalizationImpl::forward(const torch::Tensor& x) {
  return ((x.to(torch::kFloat64) - mean_) / (var_.sqrt() + eps_)).to(torch::kFloat32);
}

void EmpiricalNormalizationImpl::update(const torch::Tensor& x) {
  torch::NoGradGuard no_grad;
  REORIENT_CHECK(x.dim() == 2 && x.size(1) == mean_.size(0), "normaliser input must be (B, dim)");
  const auto xd = x.to(torch::kFloat64);
  const double b = static_cast<double>(x.size(0));
  if (b == 0) return;
  merge(b, xd.mean(0), xd.var(0, /*unbiased=*/false));
}

void EmpiricalNormalizationImpl::merge(double b, const torch::Tensor& mean_b,
                                       const torch::Tensor& var_b) {
  torch::NoGradGuard no_grad;
  if (b <= 0) return;
  const double count = count_.item<double>() + b;
  const double rate = b / count;
  const auto delta = mean_b - mean_;
  mean_.add_(rate * delta);
  var_.add_(rate * (var_b - var_ + delta * (mean_b - mean_)));
  count_.fill_(count);
}

ActorCriticImpl::ActorCriticImpl(int actor_dim, int critic_dim, int num_actions,
                                 const PolicyNetConfig& cfg)
    : actor_dim_(actor_dim), critic_dim_(critic_dim), num_actions_(num_actions), cfg_(cfg) {
  actor_ = register_module("actor", Mlp(actor_dim, cfg.actor_hidden, num_actions, cfg.activation));
  critic_ = register_module("critic", Mlp(critic_dim, cfg.critic_hidden, 1, cfg.activation));
  actor_norm_ = register_module("actor_obs_normalizer", EmpiricalNormalization(actor_dim));
  critic_norm_ = register_module("critic_obs_normalizer", EmpiricalNormalization(critic_dim));
  if (cfg.std_type == StdType::kScalar) {
    std_param_ = register_parameter("std", torch::full({num_actions}, cfg.init_std));
  } else {
    std_param_ = register_parameter("log_std", torch::full({num_actions}, std::log(cfg.init_std)));
  }
}

torch::Tensor ActorCriticImpl::action_std() const {
  if (cfg_.std_type == StdType::kScalar) return std_param_.clamp_min(cfg_.min_std);
  return std_param_.exp();
}

void ActorCriticImpl::limit_std(double max_std) {
  if (!std::isfinite(max_std)) return;
  REORIENT_CHECK(max_std > 0, "limit_std: the bound must be positive");
  torch::NoGradGuard no_grad;
  if (cfg_.std_type == StdType::kScalar)
    std_param_.clamp_max_(max_std);
  else
    std_param_.clamp_max_(std::log(max_std));
}

std::pair<torch::Tensor, torch::Tensor> ActorCriticImpl::distribution(
    const torch::Tensor& actor_obs) {
  const auto x = cfg_.obs_normalization ? actor_norm_->forward(actor_obs) : actor_obs;
  const auto mean = actor_->forward(x);
  return {mean, action_std().expand_as(mean)};
}

torch::Tensor ActorCriticImpl::value(const torch::Tensor& critic_obs) {
  const auto x = cfg_.obs_normalization ? critic_norm_->forward(critic_obs) : critic_obs;
  return critic_->forward(x).squeeze(-1);
}

torch::Tensor ActorCriticImpl::act_inference(const torch::Tensor& actor_obs) {
  torch::NoGradGuard no_grad;
  return distribution(actor_obs).first;
}

void ActorCriticImpl::update_normalizers(const torch::Tensor& actor_obs,
                                         const torch::Tensor& critic_obs,
                                         Collective* collective) {
  if (!cfg_.obs_normalization) return;
  if (!collective || collective->world() == 1) {
    actor_norm_->update(actor_obs);
    critic_norm_->update(critic_obs);
    return;
  }
  // Every rank merges the union of the ranks' batches: one all-reduce of [rows, sum, sum of
  // squares] of both inputs, in float64.
  torch::NoGradGuard no_grad;
  const auto a = actor_obs.to(torch::kFloat64), c = critic_obs.to(torch::kFloat64);
  torch::Tensor m = torch::cat({torch::full({1}, static_cast<double>(a.size(0)), torch::kFloat64),
                                a.sum(0), a.pow(2).sum(0), c.sum(0), c.pow(2).sum(0)});
  collective->all_reduce_sum(m);
  const double n = m[0].item<double>();
  const std::int64_t da = a.size(1), dc = c.size(1);
  auto merge = [&](EmpiricalNormalization& norm, std::int64_t at, std::int64_t d) {
    const auto mean = m.narrow(0, at, d) / n;
    const auto var = (m.narrow(0, at + d, d) / n - mean.pow(2)).clamp_min(0.0);
    norm->merge(n, mean, var);
  };
  merge(actor_norm_, 1, da);
  merge(critic_norm_, 1 + 2 * da, dc);
}

std::vector<torch::Tensor> ActorCriticImpl::actor_parameters() const {
  auto p = actor_->parameters();
  p.push_back(std_param_);
  return p;
}

std::vector<torch::Tensor> ActorCriticImpl::critic_parameters() const {
  return critic_->parameters();
}

torch::Tensor ActorCriticImpl::log_prob(const torch::Tensor& mean, const torch::Tensor& std,
                                        const torch::Tensor& actions) {
  const double half_log_2pi = 0.5 * std::log(2.0 * kPi);
  const auto z = (actions - mean) / std;
  return (-0.5 * z * z - std.log() - half_log_2pi).sum(-1);
}

torch::Tensor ActorCriticImpl::entropy(const torch::Tensor& std) {
  return (0.5 + 0.5 * std::log(2.0 * kPi) + std.log()).sum(-1);
}

torch::Tensor ActorCriticImpl::kl(const torch::Tensor& mean_old, const torch::Tensor& std_old,
                                  const torch::Tensor& mean_new, const torch::Tensor& std_new) {
  const auto d = mean_old - mean_new;
  return ((std_new / std_old).log() + (std_old * std_old + d * d) / (2.0 * std_new * std_new) -
          0.5)
      .sum(-1);
}

}  // namespace reorient::learn
