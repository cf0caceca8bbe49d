#include "engine/learn/collective.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "engine/core/error.h"
#include "engine/learn/free_port.h"
#include "engine/learn/ppo.h"
#include "engine/learn/ppo_modules.h"
#include "engine/learn/ppo_storage.h"

namespace reorient::learn {
namespace {

/// Runs body(rank, collective) on `world` threads, each one rank of a Gloo group on loopback
/// (one process: the ranks share nothing but the sockets).
void run_ranks(int world, const std::function<void(int, Collective&)>& body) {
  const int port = free_loopback_port();
  std::vector<std::thread> threads;
  std::vector<std::string> errors(static_cast<std::size_t>(world));
  for (int r = 0; r < world; ++r)
    threads.emplace_back([&, r] {
      try {
        RankInfo info;
        info.rank = r;
        info.world = world;
        info.master_port = port;
        info.timeout_s = 30;
        auto c = Collective::connect(info);
        body(r, *c);
      } catch (const std::exception& e) {
        errors[static_cast<std::size_t>(r)] = e.what();
      }
    });
  for (auto& t : threads) t.join();
  for (int r = 0; r < world; ++r) EXPECT_EQ(errors[static_cast<std::size_t>(r)], "") << "rank " << r;
}

TEST(Collective, SumsBroadcastsAveragesAndAgreesOnAFlag) {
  at::set_num_threads(1);
  std::vector<torch::Tensor> sums(2), bcast(2), avg_a(2), avg_b(2);
  std::vector<int> any_true(2), any_false(2);
  run_ranks(2, [&](int r, Collective& c) {
    torch::Tensor s = torch::full({3}, double(r + 1), torch::kFloat64);
    c.all_reduce_sum(s);
    sums[r] = s;
    torch::Tensor b = torch::full({2}, float(10 * r + 5));
    c.broadcast(b, 0);
    bcast[r] = b;
    // Two tensors of other shapes, one undefined (skipped), averaged in one all-reduce.
    torch::Tensor x = torch::full({2, 2}, float(r)), y = torch::full({3}, float(4 * r));
    c.average({x, torch::Tensor(), y});
    avg_a[r] = x, avg_b[r] = y;
    any_true[r] = c.any(r == 1);
    any_false[r] = c.any(false);
  });
  for (int r = 0; r < 2; ++r) {
    EXPECT_TRUE(torch::equal(sums[r], torch::full({3}, 3.0, torch::kFloat64))) << sums[r];
    EXPECT_TRUE(torch::equal(bcast[r], torch::full({2}, 5.0f)));
    EXPECT_TRUE(torch::allclose(avg_a[r], torch::full({2, 2}, 0.5f)));
    EXPECT_TRUE(torch::allclose(avg_b[r], torch::full({3}, 2.0f)));
    EXPECT_TRUE(any_true[r]);
    EXPECT_FALSE(any_false[r]);
  }
}

TEST(Collective, OneRankIsTheIdentityAndBadLaunchesAreRefused) {
  auto c = Collective::connect(RankInfo{});
  torch::Tensor t = torch::full({2}, 3.0f);
  c->all_reduce_sum(t);
  c->average({t});
  EXPECT_TRUE(torch::equal(t, torch::full({2}, 3.0f)));
  EXPECT_TRUE(c->any(true));
  RankInfo bad;
  bad.rank = 2;
  bad.world = 2;
  EXPECT_THROW(Collective::connect(bad), RunError);

  // The launcher's variables: malformed values and a missing master are named.
  auto with_env = [](std::vector<std::pair<const char*, const char*>> vars) {
    for (const char* n : {"RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT", "SLURM_PROCID",
                          "SLURM_NTASKS", "SLURM_JOB_ID", "SLURM_LAUNCH_NODE_IPADDR"})
      unsetenv(n);
    for (auto [n, v] : vars) setenv(n, v, 1);
  };
  auto error_of = [] {
    try {
      RankInfo::from_environment();
    } catch (const RunError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  with_env({});
  EXPECT_FALSE(RankInfo::from_environment().distributed());
  with_env({{"RANK", "1"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "10.0.0.1"}, {"MASTER_PORT", "4000"}});
  RankInfo r = RankInfo::from_environment();
  EXPECT_EQ(r.rank, 1);
  EXPECT_EQ(r.world, 2);
  EXPECT_EQ(r.master_addr, "10.0.0.1");
  EXPECT_EQ(r.master_port, 4000);
  with_env({{"RANK", "2"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}});
  EXPECT_NE(error_of().find("RANK"), std::string::npos) << error_of();
  with_env({{"RANK", "0"}, {"WORLD_SIZE", "two"}});
  EXPECT_NE(error_of().find("WORLD_SIZE"), std::string::npos);
  with_env({{"RANK", "0"}, {"WORLD_SIZE", "2"}});
  EXPECT_NE(error_of().find("MASTER_ADDR"), std::string::npos);
  with_env({{"RANK", "0"}});
  EXPECT_NE(error_of().find("go together"), std::string::npos);
  // Slurm's: the port from the job id.
  with_env({{"SLURM_PROCID", "1"}, {"SLURM_NTASKS", "3"}, {"SLURM_JOB_ID", "123456"},
            {"SLURM_LAUNCH_NODE_IPADDR", "10.1.2.3"}});
  r = RankInfo::from_environment();
  EXPECT_EQ(r.rank, 1);
  EXPECT_EQ(r.world, 3);
  EXPECT_EQ(r.master_addr, "10.1.2.3");
  EXPECT_EQ(r.master_port, 20000 + 123456 % 10000);
  with_env({});
}

// An unreachable rendezvous is an error within the timeout, not a hang.
TEST(Collective, AnAbsentPeerIsAnErrorWithinTheTimeout) {
  RankInfo info;
  info.rank = 1;  // a client whose server (rank 0) never comes
  info.world = 2;
  info.master_port = free_loopback_port();
  info.timeout_s = 2;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    Collective::connect(info);
    ADD_FAILURE() << "joined a group without its rank 0";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("rank 1 of 2"), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(60));
}

/// A rollout of `envs` envs under `model`, as the runner collects one (random observations).
RolloutStorage rollout(ActorCritic& model, const torch::Tensor& actor_obs,
                       const torch::Tensor& critic_obs, const torch::Tensor& rewards,
                       const torch::Tensor& dones, const torch::Tensor& noise) {
  const int T = static_cast<int>(actor_obs.size(0)), E = static_cast<int>(actor_obs.size(1));
  RolloutStorage st(T, E, static_cast<int>(actor_obs.size(2)), static_cast<int>(critic_obs.size(2)),
                    static_cast<int>(noise.size(2)));
  torch::NoGradGuard no_grad;
  for (int t = 0; t < T; ++t) {
    auto [mean, std] = model->distribution(actor_obs[t]);
    Transition tr;
    tr.actor_obs = actor_obs[t];
    tr.critic_obs = critic_obs[t];
    tr.actions = mean + std * noise[t];
    tr.log_probs = ActorCriticImpl::log_prob(mean, std, tr.actions);
    tr.values = model->value(critic_obs[t]);
    tr.rewards = rewards[t];
    tr.dones = dones[t];
    tr.mean = mean;
    tr.std = std;
    st.add(tr);
  }
  return st;
}

// The equivalence data parallelism rests on: two ranks, each updating on half of the envs, end
// with the parameters (and normalisers) of one rank updating on all of them. One mini-batch per
// epoch, so that a rank's mini-batch is exactly its half of the union's.
TEST(Collective, TwoRankPpoUpdateEqualsOneRankOnTheUnionOfTheBatches) {
  at::set_num_threads(1);
  const int T = 6, E = 8, Da = 5, Dc = 7, A = 3;
  torch::manual_seed(3);
  const auto actor_obs = torch::randn({T, E, Da}) * 2 + 1, critic_obs = torch::randn({T, E, Dc});
  const auto rewards = torch::randn({T, E}), noise = torch::randn({T, E, A});
  const auto dones = (torch::rand({T, E}) < 0.15).to(torch::kFloat32);
  const auto last_values = torch::randn({E});
  PolicyNetConfig net;
  net.actor_hidden = {16};
  net.critic_hidden = {16};
  PpoAlgoConfig algo;
  algo.num_mini_batches = 1;
  algo.num_learning_epochs = 4;
  algo.learning_rate = 3e-3;
  algo.max_grad_norm = 0.05;  // clipping active: it must act on the averaged gradient
  auto make_model = [&] {
    torch::manual_seed(11);
    return ActorCritic(Da, Dc, A, net);
  };
  auto rows = [](const torch::Tensor& x, int r) { return x.narrow(1, r * 4, 4).contiguous(); };

  // One rank, all 8 envs.
  ActorCritic one = make_model();
  for (int t = 0; t < T; ++t) one->update_normalizers(actor_obs[t], critic_obs[t]);
  RolloutStorage all = rollout(one, actor_obs, critic_obs, rewards, dones, noise);
  all.compute_returns(last_values, 0.99, 0.95, true);
  Ppo ppo_one(one, algo);
  const UpdateStats s_one = ppo_one.update(all, at::make_generator<at::CPUGeneratorImpl>(1));

  // Two ranks, 4 envs each.
  // (Both built here: torch's default generator, which seeds the layers, is process-wide.)
  std::vector<ActorCritic> models = {make_model(), make_model()};
  std::vector<UpdateStats> stats(2);
  run_ranks(2, [&](int r, Collective& c) {
    ActorCritic m = models[r];
    for (int t = 0; t < T; ++t)
      m->update_normalizers(rows(actor_obs, r)[t], rows(critic_obs, r)[t], &c);
    RolloutStorage mine = rollout(m, rows(actor_obs, r), rows(critic_obs, r),
                                  rewards.narrow(1, r * 4, 4).contiguous(),
                                  dones.narrow(1, r * 4, 4).contiguous(), rows(noise, r));
    mine.compute_returns(last_values.narrow(0, r * 4, 4).contiguous(), 0.99, 0.95, true, &c);
    Ppo ppo(m, algo);
    std::shared_ptr<Collective> shared(&c, [](Collective*) {});
    ppo.set_collective(shared);
    stats[r] = ppo.update(mine, at::make_generator<at::CPUGeneratorImpl>(100 + r));
  });
  const auto p1 = one->named_parameters();
  for (int r = 0; r < 2; ++r) {
    const auto pr = models[r]->named_parameters();
    for (const auto& kv : p1) {
      const auto d = (pr[kv.key()] - kv.value()).abs().max().item<double>();
      EXPECT_LT(d, 2e-5) << "rank " << r << " " << kv.key();
    }
    const auto b1 = one->named_buffers(), br = models[r]->named_buffers();
    for (const auto& kv : b1)
      EXPECT_TRUE(torch::allclose(br[kv.key()], kv.value(), 1e-9, 1e-9)) << kv.key();
    EXPECT_NEAR(stats[r].kl, s_one.kl, 1e-5);
    EXPECT_NEAR(stats[r].value_loss, s_one.value_loss, 1e-4 * (1 + s_one.value_loss));
    EXPECT_DOUBLE_EQ(stats[r].learning_rate, s_one.learning_rate);
  }
  // The update did move the parameters (the comparison is not of two untouched models).
  ActorCritic fresh = make_model();
  EXPECT_GT((fresh->parameters()[0] - one->parameters()[0]).abs().max().item<double>(), 1e-4);
}

}  // namespace
}  // namespace reorient::learn
