#include "engine/learn/ppo.h"

#include <gtest/gtest.h>

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>
#include <limits>

namespace reorient::learn {
namespace {

TEST(Ppo, ClippedSurrogateOnHandComputedInputs) {
  // ratios 1.5, 0.5, 1.1, 0.7 with advantages 1, 1, -2, -1 and clip 0.2:
  // max(-1.5, -1.2) = -1.2; max(-0.5, -0.8) = -0.5; max(2.2, 2.2) = 2.2; max(0.7, 0.8) = 0.8.
  const auto ratio = torch::tensor({1.5f, 0.5f, 1.1f, 0.7f});
  const auto adv = torch::tensor({1.0f, 1.0f, -2.0f, -1.0f});
  const auto old_lp = torch::tensor({0.3f, -1.0f, 2.0f, 0.0f});
  const auto loss = surrogate_loss(old_lp + ratio.log(), old_lp, adv, 0.2);
  EXPECT_NEAR(loss.item<double>(), (-1.2 - 0.5 + 2.2 + 0.8) / 4, 1e-6);
}

TEST(Ppo, ClippedValueLossOnHandComputedInputs) {
  // V - V_old = 0.5 (clipped to 0.2: V_c = 0.7), -0.5 (V_c = 2.3), -0.1 (inside the clip).
  const auto v = torch::tensor({1.0f, 2.0f, 0.0f});
  const auto v_old = torch::tensor({0.5f, 2.5f, 0.1f});
  const auto ret = torch::tensor({2.0f, 1.0f, 0.0f});
  EXPECT_NEAR(value_loss(v, v_old, ret, 0.2, true).item<double>(), (1.69 + 1.69 + 0.0) / 3, 1e-6);
  EXPECT_NEAR(value_loss(v, v_old, ret, 0.2, false).item<double>(), (1.0 + 1.0 + 0.0) / 3, 1e-6);
}

TEST(Ppo, AdaptiveKlRuleMovesLrAsSpecified) {
  PpoAlgoConfig c;  // desired 0.016, factor 1.5, bounds [1e-5, 1e-2]
  EXPECT_DOUBLE_EQ(adapt_learning_rate(5e-4, 0.04, c), 5e-4 / 1.5);    // > 2 x desired
  EXPECT_DOUBLE_EQ(adapt_learning_rate(5e-4, 0.0321, c), 5e-4 / 1.5);
  EXPECT_DOUBLE_EQ(adapt_learning_rate(5e-4, 0.032, c), 5e-4);         // at 2x: unchanged
  EXPECT_DOUBLE_EQ(adapt_learning_rate(5e-4, 0.02, c), 5e-4);
  EXPECT_DOUBLE_EQ(adapt_learning_rate(5e-4, 0.008, c), 5e-4);         // at 1/2 x: unchanged
  EXPECT_DOUBLE_EQ(adapt_learning_rate(5e-4, 0.005, c), 5e-4 * 1.5);   // < desired / 2
  EXPECT_DOUBLE_EQ(adapt_learning_rate(5e-4, 0.0, c), 5e-4);           // KL 0: no increase
  EXPECT_DOUBLE_EQ(adapt_learning_rate(1.2e-5, 1.0, c), 1e-5);         // lower bound
  EXPECT_DOUBLE_EQ(adapt_learning_rate(9e-3, 1e-4, c), 1e-2);          // upper bound
  c.schedule = LrSchedule::kFixed;
  EXPECT_DOUBLE_EQ(adapt_learning_rate(5e-4, 1.0, c), 5e-4);
}

/// A rollout whose stored policy is far from the current one (old mean +5): every mini-batch's
/// KL is huge, so the update must divide the lr by 1.5 per mini-batch down to the floor.
TEST(Ppo, UpdateAppliesTheKlRulePerMiniBatchWithinBounds) {
  torch::manual_seed(0);
  PolicyNetConfig net;
  net.actor_hidden = {8};
  net.critic_hidden = {8};
  ActorCritic ac(3, 4, 2, net);
  RolloutStorage st(8, 4, 3, 4, 2);
  for (int t = 0; t < 8; ++t) {
    Transition tr{torch::randn({4, 3}), torch::randn({4, 4}), torch::randn({4, 2}),
                  torch::randn({4}),    torch::zeros({4}),    torch::randn({4}),
                  torch::randn({4}),    torch::full({4, 2}, 5.0f), torch::ones({4, 2})};
    st.add(tr);
  }
  st.compute_returns(torch::zeros({4}), 0.99, 0.95, true);
  PpoAlgoConfig c;
  c.num_learning_epochs = 2;
  c.num_mini_batches = 2;
  c.learning_rate = 5e-4;
  Ppo ppo(ac, c);
  auto gen = at::make_generator<at::CPUGeneratorImpl>(1);
  const auto s = ppo.update(st, gen);
  EXPECT_TRUE(s.finite);
  EXPECT_GT(s.kl, 2 * c.desired_kl);
  EXPECT_NEAR(s.learning_rate, 5e-4 / std::pow(1.5, 4), 1e-12);  // 2 epochs x 2 mini-batches
  EXPECT_DOUBLE_EQ(ppo.optimizer().param_groups()[0].options().get_lr(), s.learning_rate);
  c.num_learning_epochs = 20;
  Ppo ppo2(ac, c);
  EXPECT_DOUBLE_EQ(ppo2.update(st, gen).learning_rate, 1e-5);
}

TEST(Ppo, StdBoundFallsLogLinearlyBetweenBeginAndEnd) {
  PolicyNetConfig p;
  p.init_std = 0.4;
  EXPECT_TRUE(std::isinf(std_bound(p, 0)));  // off by default
  p.std_decay = {0.1, 10, 30};
  EXPECT_DOUBLE_EQ(std_bound(p, 0), 0.4);
  EXPECT_DOUBLE_EQ(std_bound(p, 10), 0.4);
  EXPECT_NEAR(std_bound(p, 20), 0.2, 1e-12);  // geometric midpoint of 0.4 and 0.1
  EXPECT_DOUBLE_EQ(std_bound(p, 30), 0.1);
  EXPECT_DOUBLE_EQ(std_bound(p, 1000), 0.1);
}

TEST(Ppo, LimitStdClampsBothParameterisations) {
  for (StdType type : {StdType::kScalar, StdType::kLog}) {
    PolicyNetConfig p;
    p.init_std = 0.5;
    p.std_type = type;
    ActorCritic ac(3, 3, 2, p);
    ac->limit_std(0.2);
    EXPECT_NEAR(ac->action_std().max().item<double>(), 0.2, 1e-6) << enum_name(type);
    ac->limit_std(0.3);  // a bound above the std changes nothing
    EXPECT_NEAR(ac->action_std().max().item<double>(), 0.2, 1e-6) << enum_name(type);
    ac->limit_std(std::numeric_limits<double>::infinity());
    EXPECT_NEAR(ac->action_std().max().item<double>(), 0.2, 1e-6) << enum_name(type);
  }
}

TEST(Ppo, PresetsAreTheSpecifiedNumbers) {
  const PpoConfig p = ppo_preset("paper");
  EXPECT_EQ(p.policy.actor_hidden, (std::vector<int>{1024, 512, 256, 128}));
  EXPECT_EQ(p.policy.critic_hidden, (std::vector<int>{1024, 512, 256, 128}));
  EXPECT_EQ(p.policy.activation, Activation::kElu);
  EXPECT_EQ(p.policy.std_type, StdType::kScalar);
  EXPECT_DOUBLE_EQ(p.policy.init_std, 1.0);
  EXPECT_TRUE(p.policy.obs_normalization);
  const auto& a = p.algorithm;
  EXPECT_DOUBLE_EQ(a.gamma, 0.99);
  EXPECT_DOUBLE_EQ(a.lam, 0.95);
  EXPECT_DOUBLE_EQ(a.clip_param, 0.2);
  EXPECT_TRUE(a.use_clipped_value_loss);
  EXPECT_DOUBLE_EQ(a.value_loss_coef, 1.0);
  EXPECT_DOUBLE_EQ(a.entropy_coef, 0.005);
  EXPECT_EQ(a.num_learning_epochs, 5);
  EXPECT_EQ(a.num_mini_batches, 4);
  EXPECT_DOUBLE_EQ(a.learning_rate, 5e-4);
  EXPECT_EQ(a.schedule, LrSchedule::kAdaptive);
  EXPECT_DOUBLE_EQ(a.desired_kl, 0.016);
  EXPECT_DOUBLE_EQ(a.min_lr, 1e-5);
  EXPECT_DOUBLE_EQ(a.max_lr, 1e-2);
  EXPECT_DOUBLE_EQ(a.max_grad_norm, 1.0);
  EXPECT_EQ(p.runner.num_steps_per_env, 64);
  EXPECT_EQ(p.runner.iterations, 3500);
  const PpoConfig s = ppo_preset("small");
  EXPECT_EQ(s.policy.actor_hidden, (std::vector<int>{128, 128}));
  EXPECT_DOUBLE_EQ(s.algorithm.desired_kl, 0.016);
  // Presets survive the JSON round trip (they validate).
  EXPECT_NO_THROW(config::parse<PpoConfig>(config::to_json(s), "config.ppo"));
}

TEST(Ppo, EnumFieldsKeepTheirJsonNames) {
  EXPECT_EQ(enum_name_list<Activation>(), (std::vector<std::string>{"elu", "relu", "tanh"}));
  EXPECT_EQ(enum_name_list<StdType>(), (std::vector<std::string>{"scalar", "log"}));
  EXPECT_EQ(enum_name_list<LrSchedule>(), (std::vector<std::string>{"adaptive", "fixed"}));
  const json j = config::to_json(ppo_preset("paper"));
  EXPECT_EQ(j["policy"]["activation"], "elu");
  EXPECT_EQ(j["policy"]["std_type"], "scalar");
  EXPECT_EQ(j["algorithm"]["schedule"], "adaptive");
  const auto c = config::parse<PpoConfig>(
      {{"policy", {{"activation", "tanh"}, {"std_type", "log"}}},
       {"algorithm", {{"schedule", "fixed"}}}},
      "config.ppo");
  EXPECT_EQ(c.policy.activation, Activation::kTanh);
  EXPECT_EQ(c.policy.std_type, StdType::kLog);
  EXPECT_EQ(c.algorithm.schedule, LrSchedule::kFixed);
  try {
    config::parse<PpoConfig>({{"policy", {{"activation", "gelu"}}}}, "config.ppo");
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.reason(), "must be one of [elu, relu, tanh], got \"gelu\"");
  }
}

std::string field_of(const json& j) {
  try {
    config::parse<PpoConfig>(j, "config.ppo");
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "(no error)";
}

TEST(Ppo, InvalidConfigsFailWithFieldPaths) {
  EXPECT_EQ(field_of({{"algorithm", {{"gamma", 1.5}}}}), "config.ppo.algorithm.gamma");
  EXPECT_EQ(field_of({{"algorithm", {{"clip_param", 0}}}}), "config.ppo.algorithm.clip_param");
  EXPECT_EQ(field_of({{"algorithm", {{"schedule", "cosine"}}}}), "config.ppo.algorithm.schedule");
  EXPECT_EQ(field_of({{"algorithm", {{"min_lr", 0.1}}}}), "config.ppo.algorithm.min_lr");
  EXPECT_EQ(field_of({{"algorithm", {{"learning_rate", 0.05}}}}),
            "config.ppo.algorithm.learning_rate");
  EXPECT_EQ(field_of({{"algorithm", {{"num_mini_batches", 0}}}}),
            "config.ppo.algorithm.num_mini_batches");
  EXPECT_EQ(field_of({{"policy", {{"activation", "gelu"}}}}), "config.ppo.policy.activation");
  EXPECT_EQ(field_of({{"policy", {{"actor_hidden", json::array()}}}}),
            "config.ppo.policy.actor_hidden");
  EXPECT_EQ(field_of({{"policy", {{"critic_hidden", {64, 0}}}}}),
            "config.ppo.policy.critic_hidden[1]");
  EXPECT_EQ(field_of({{"policy", {{"init_std", 1e-7}}}}), "config.ppo.policy.min_std");
  EXPECT_EQ(field_of({{"policy", {{"std_decay", {{"final_std", 0.1}, {"begin", 5}}}}}}),
            "config.ppo.policy.std_decay.end");
  EXPECT_EQ(field_of({{"policy", {{"init_std", 0.2}, {"std_decay", {{"final_std", 0.3}, {"end", 9}}}}}}),
            "config.ppo.policy.std_decay.final_std");
  EXPECT_EQ(field_of({{"policy", {{"std_decay", {{"final_std", -1}}}}}}),
            "config.ppo.policy.std_decay.final_std");
  EXPECT_EQ(field_of({{"runner", {{"num_steps_per_env", 0}}}}),
            "config.ppo.runner.num_steps_per_env");
  EXPECT_EQ(field_of({{"runner", {{"itterations", 3}}}}), "config.ppo.runner.itterations");
  try {
    ppo_preset("huge");
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "preset");
    EXPECT_NE(std::string(e.what()).find("paper, small"), std::string::npos);
  }
}

}  // namespace
}  // namespace reorient::learn
