#include "engine/learn/ppo_modules.h"

#include <gtest/gtest.h>

#include <cmath>

namespace reorient::learn {
namespace {

TEST(PpoModules, NormaliserMatchesBatchStatisticsAfterSeveralMerges) {
  torch::manual_seed(3);
  EmpiricalNormalization norm(3);
  std::vector<torch::Tensor> parts;
  const int sizes[] = {7, 64, 1, 200, 33};
  for (int i = 0; i < 5; ++i) {
    // Different scales and offsets per batch so a plain average of batch means would be wrong.
    auto x = torch::randn({sizes[i], 3}) * (1.0 + i) + torch::tensor({1.0f * i, -2.0f, 5.0f});
    parts.push_back(x);
    norm->update(x);
  }
  const auto all = torch::cat(parts).to(torch::kFloat64);
  EXPECT_DOUBLE_EQ(norm->count(), 305.0);
  EXPECT_LT((norm->mean() - all.mean(0)).abs().max().item<double>(), 1e-10);
  EXPECT_LT((norm->var() - all.var(0, /*unbiased=*/false)).abs().max().item<double>(), 1e-10);
  const auto y = norm->forward(all.to(torch::kFloat32));
  const auto expect = (all - all.mean(0)) / (all.var(0, false).sqrt() + 1e-2);
  EXPECT_LT((y.to(torch::kFloat64) - expect).abs().max().item<double>(), 1e-5);
}

TEST(PpoModules, FreshNormaliserIsIdentity) {
  EmpiricalNormalization norm(2);
  const auto x = torch::tensor({{1.0f, -3.0f}});
  EXPECT_TRUE(torch::allclose(norm->forward(x), x / 1.01f));
}

TEST(PpoModules, AsymmetricActorCriticShapesAndStd) {
  PolicyNetConfig cfg;
  cfg.actor_hidden = {16, 8};
  cfg.critic_hidden = {12};
  cfg.init_std = 0.7;
  ActorCritic ac(5, 9, 3, cfg);
  auto [mean, std] = ac->distribution(torch::randn({4, 5}));
  EXPECT_EQ(mean.sizes(), (std::vector<int64_t>{4, 3}));
  EXPECT_EQ(std.sizes(), (std::vector<int64_t>{4, 3}));
  EXPECT_NEAR(std[2][1].item<double>(), 0.7, 1e-6);
  EXPECT_EQ(ac->value(torch::randn({4, 9})).sizes(), (std::vector<int64_t>{4}));
  EXPECT_THROW(ac->value(torch::randn({4, 5})), c10::Error);  // the critic reads 9 dims
  const auto params = ac->named_parameters();
  EXPECT_TRUE(params.contains("std"));
  cfg.std_type = StdType::kLog;
  ActorCritic ac_log(5, 9, 3, cfg);
  EXPECT_TRUE(ac_log->named_parameters().contains("log_std"));
  EXPECT_NEAR(ac_log->action_std()[0].item<double>(), 0.7, 1e-6);
  // Actor params = MLP (2 hidden + out: 3 weights, 3 biases) + std; critic (1 hidden + out).
  EXPECT_EQ(ac->actor_parameters().size(), 7u);
  EXPECT_EQ(ac->critic_parameters().size(), 4u);
}

TEST(PpoModules, GaussianFormulasMatchClosedForms) {
  const auto mean = torch::tensor({{0.0f, 1.0f}});
  const auto std = torch::tensor({{1.0f, 2.0f}});
  const auto a = torch::tensor({{0.5f, -1.0f}});
  const double lp = -0.5 * 0.25 - 0.5 * std::log(2 * M_PI) +
                    (-0.5 * 1.0 - std::log(2.0) - 0.5 * std::log(2 * M_PI));
  EXPECT_NEAR(ActorCriticImpl::log_prob(mean, std, a).item<double>(), lp, 1e-5);
  const double ent = 2 * (0.5 + 0.5 * std::log(2 * M_PI)) + std::log(2.0);
  EXPECT_NEAR(ActorCriticImpl::entropy(std).item<double>(), ent, 1e-5);
  // KL(N(0,1) || N(1,2)) = log 2 + (1 + 1) / 8 - 1/2; identical distributions give 0.
  const auto k = ActorCriticImpl::kl(torch::tensor({{0.0f}}), torch::tensor({{1.0f}}),
                                     torch::tensor({{1.0f}}), torch::tensor({{2.0f}}));
  EXPECT_NEAR(k.item<double>(), std::log(2.0) + 0.25 - 0.5, 1e-6);
  EXPECT_NEAR(ActorCriticImpl::kl(mean, std, mean, std).item<double>(), 0.0, 1e-7);
}

}  // namespace
}  // namespace reorient::learn
