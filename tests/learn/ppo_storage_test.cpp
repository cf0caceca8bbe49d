#include "engine/learn/ppo_storage.h"

#include <gtest/gtest.h>

#include <ATen/CPUGeneratorImpl.h>

#include <set>

namespace reorient::learn {
namespace {

// Two envs, three steps, gamma 0.9, lambda 0.5 (numbers chosen so the recursion is checkable by
// hand). Env 0 runs through and bootstraps from last_values. Env 1 terminates at t = 0 (no
// bootstrap) and times out at t = 2 (bootstrap through the reward: 2 + 0.9 * V(s_2) = 5.6).
TEST(PpoStorage, GaeMatchesHandComputationWithTimeOutsAndTerminations) {
  const double gamma = 0.9, lam = 0.5;
  RolloutStorage st(3, 2, 1, 1, 1);
  const float raw_r[3][2] = {{1, 1}, {2, 0}, {3, 2}};
  const float v[3][2] = {{0.5f, 2}, {1.0f, 1}, {1.5f, 4}};
  const bool term[3][2] = {{false, true}, {false, false}, {false, false}};
  const bool trunc[3][2] = {{false, false}, {false, false}, {false, true}};
  for (int t = 0; t < 3; ++t) {
    Transition tr;
    tr.actor_obs = torch::zeros({2, 1});
    tr.critic_obs = torch::zeros({2, 1});
    tr.actions = torch::zeros({2, 1});
    tr.mean = torch::zeros({2, 1});
    tr.std = torch::ones({2, 1});
    tr.log_probs = torch::zeros({2});
    tr.values = torch::tensor({v[t][0], v[t][1]});
    const auto te = torch::tensor({term[t][0], term[t][1]});
    const auto tt = torch::tensor({trunc[t][0], trunc[t][1]});
    tr.rewards =
        bootstrap_time_outs(torch::tensor({raw_r[t][0], raw_r[t][1]}), tr.values, tt, gamma);
    tr.dones = torch::logical_or(te, tt).to(torch::kFloat32);
    st.add(tr);
  }
  EXPECT_FLOAT_EQ(st.rewards()[2][1].item<float>(), 5.6f);
  st.compute_returns(torch::tensor({2.0f, 10.0f}), gamma, lam, /*normalize=*/false);
  // env 0: deltas 1.4, 2.35, 3.3; A2 = 3.3, A1 = 2.35 + 0.45 * 3.3, A0 = 1.4 + 0.45 * A1.
  // env 1: A2 = 5.6 - 4 = 1.6, A1 = 0 + 0.9 * 4 - 1 + 0.45 * 1.6 = 3.32, A0 = 1 - 2 = -1.
  const double expect_adv[3][2] = {{3.12575, -1.0}, {3.835, 3.32}, {3.3, 1.6}};
  for (int t = 0; t < 3; ++t) {
    for (int e = 0; e < 2; ++e) {
      EXPECT_NEAR(st.advantages()[t][e].item<double>(), expect_adv[t][e], 1e-5) << t << "," << e;
      EXPECT_NEAR(st.returns()[t][e].item<double>(), expect_adv[t][e] + v[t][e], 1e-5);
    }
  }
}

TEST(PpoStorage, AdvantagesAreNormalisedOverTheRollout) {
  RolloutStorage st(4, 3, 2, 2, 1);
  torch::manual_seed(0);
  for (int t = 0; t < 4; ++t) {
    Transition tr{torch::randn({3, 2}), torch::randn({3, 2}), torch::randn({3, 1}),
                  torch::randn({3}),    torch::zeros({3}),    torch::randn({3}),
                  torch::zeros({3}),    torch::zeros({3, 1}), torch::ones({3, 1})};
    st.add(tr);
  }
  st.compute_returns(torch::zeros({3}), 0.99, 0.95, true);
  EXPECT_NEAR(st.advantages().mean().item<double>(), 0.0, 1e-6);
  EXPECT_NEAR(st.advantages().std().item<double>(), 1.0, 1e-4);
  // Returns are computed from the raw advantages, before normalisation.
  EXPECT_GT((st.returns() - st.values() - st.advantages()).abs().max().item<double>(), 1e-3);
}

TEST(PpoStorage, MiniBatchesPartitionOnePermutation) {
  RolloutStorage st(5, 4, 1, 1, 1);
  for (int t = 0; t < 5; ++t) {
    Transition tr;
    // Row id (t * E + e) in the actor observation to check which rows a mini-batch holds.
    tr.actor_obs = (torch::arange(4) + 4 * t).to(torch::kFloat32).reshape({4, 1});
    tr.critic_obs = tr.actor_obs * 2;
    tr.actions = tr.mean = torch::zeros({4, 1});
    tr.std = torch::ones({4, 1});
    tr.rewards = tr.dones = tr.values = tr.log_probs = torch::zeros({4});
    st.add(tr);
  }
  st.compute_returns(torch::zeros({4}), 0.99, 0.95, false);
  auto gen = at::make_generator<at::CPUGeneratorImpl>(7);
  const auto idx = st.mini_batch_indices(3, gen);  // 20 rows -> 3 x 6, 2 dropped
  ASSERT_EQ(idx.size(), 3u);
  std::set<int> seen;
  for (const auto& i : idx) {
    ASSERT_EQ(i.size(0), 6);
    const auto mb = st.gather(i);
    for (int k = 0; k < 6; ++k) {
      const int row = static_cast<int>(mb.actor_obs[k][0].item<float>());
      EXPECT_EQ(row, i[k].item<long>());
      EXPECT_FLOAT_EQ(mb.critic_obs[k][0].item<float>(), 2.0f * row);
      EXPECT_TRUE(seen.insert(row).second) << "row " << row << " twice";
    }
  }
  EXPECT_EQ(seen.size(), 18u);
}

}  // namespace
}  // namespace reorient::learn
