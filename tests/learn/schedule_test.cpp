#include "engine/learn/schedule.h"

#include <gtest/gtest.h>

#include <cmath>

namespace reorient::learn {
namespace {

TEST(Schedule, WarmupIsLinearThenCosineToMin) {
  const double base = 1e-3, lo = 1e-5;
  EXPECT_DOUBLE_EQ(warmup_cosine_lr(0, 110, 10, base, lo), base * 0.1);
  EXPECT_DOUBLE_EQ(warmup_cosine_lr(4, 110, 10, base, lo), base * 0.5);
  EXPECT_DOUBLE_EQ(warmup_cosine_lr(10, 110, 10, base, lo), base);
  EXPECT_NEAR(warmup_cosine_lr(60, 110, 10, base, lo), lo + 0.5 * (base - lo), 1e-15);
  EXPECT_NEAR(warmup_cosine_lr(110, 110, 10, base, lo), lo, 1e-15);
  EXPECT_NEAR(warmup_cosine_lr(500, 110, 10, base, lo), lo, 1e-15);
  for (int s = 10; s < 110; ++s)
    EXPECT_GE(warmup_cosine_lr(s, 110, 10, base, lo), warmup_cosine_lr(s + 1, 110, 10, base, lo));
}

TEST(Schedule, NoWarmupStartsAtBase) {
  EXPECT_DOUBLE_EQ(warmup_cosine_lr(0, 100, 0, 2.0, 0.0), 2.0);
}

}  // namespace
}  // namespace reorient::learn

#include <torch/torch.h>

namespace reorient::learn {
namespace {

TEST(SetLearningRate, SetsEveryAdamGroupAndRefusesOthers) {
  auto a = torch::zeros({2}, torch::requires_grad());
  auto b = torch::zeros({3}, torch::requires_grad());
  torch::optim::Adam adam({a}, torch::optim::AdamOptions(1e-3));
  adam.add_param_group(
      torch::optim::OptimizerParamGroup({b}, std::make_unique<torch::optim::AdamOptions>(5e-4)));
  set_learning_rate(adam, 0.25);
  for (auto& g : adam.param_groups())
    EXPECT_DOUBLE_EQ(static_cast<torch::optim::AdamOptions&>(g.options()).lr(), 0.25);
  torch::optim::AdamW adamw({a}, torch::optim::AdamWOptions(1e-3));
  set_learning_rate(adamw, 0.5);
  EXPECT_DOUBLE_EQ(
      static_cast<torch::optim::AdamWOptions&>(adamw.param_groups()[0].options()).lr(), 0.5);
  torch::optim::SGD sgd({a}, torch::optim::SGDOptions(0.1));
  EXPECT_THROW(set_learning_rate(sgd, 0.5), std::invalid_argument);
}

}  // namespace
}  // namespace reorient::learn
