#include "engine/learn/frozen_encoder_input.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "engine/core/error.h"
#include "engine/core/rng.h"
#include "engine/geometry/so3.h"
#include "engine/learn/flow_features.h"
#include "engine/learn/ppo_runner.h"

namespace reorient::learn {
namespace {

/// A small encoder that is quick to run: 64 points, two stages.
nn::PointNet2Encoder tiny_encoder(int embedding = 16) {
  nn::EncoderConfig c;
  c.num_points = 64;
  c.stages = {{0.5, 0.4, 8, {6, 16, 16}}, {0.5, 1.0, 8, {19, 32, 32}}};
  c.head = {32, embedding};
  c.embedding_dim = embedding;
  torch::manual_seed(3);
  return nn::PointNet2Encoder(c);
}

/// A vision env without physics: random proprio / critic rows and random clouds; every env's
/// goal changes every `goal_every` steps (its goal_version then increments).
class FakeVisionEnv : public VecEnv {
 public:
  FakeVisionEnv(int envs, int points, int goal_every)
      : envs_(envs), points_(points), goal_every_(goal_every), version_(envs, 0) {}
  VecEnvSpec spec() const override {
    return {envs_, 4, 133, 190, "proprio", "critic"};
  }
  VecStep reset() override { return make(); }
  VecStep step(const torch::Tensor&) override {
    ++t_;
    return make();
  }
  int goal_changes = 0;

 private:
  VecStep make() {
    VecStep s;
    s.actor_obs = torch::randn({envs_, 133});
    s.critic_obs = torch::randn({envs_, 190});
    s.reward = torch::randn({envs_});
    s.terminated = torch::zeros({envs_}, torch::kBool);
    s.truncated = torch::zeros({envs_}, torch::kBool);
    s.clouds.current = torch::rand({envs_, points_, 6});
    s.clouds.current_mask = torch::ones({envs_, points_}, torch::kUInt8);
    s.clouds.current_centroid = torch::randn({envs_, 3});
    if (!goal_.defined() || (t_ > 0 && t_ % goal_every_ == 0)) {
      goal_ = torch::rand({envs_, points_, 6});
      goal_centroid_ = torch::randn({envs_, 3});
      if (t_ > 0)
        for (auto& v : version_) ++v, ++goal_changes;
    }
    s.clouds.goal = goal_;
    s.clouds.goal_centroid = goal_centroid_;
    s.clouds.goal_version = torch::tensor(version_, torch::kInt64);
    return s;
  }
  int envs_, points_, goal_every_, t_ = 0;
  std::vector<std::int64_t> version_;
  torch::Tensor goal_, goal_centroid_;
};

TEST(FrozenEncoderInput, LayoutIs395ForThePapersSizesAndBlocksSitAtTheirOffsets) {
  FrozenEncoderLayout paper;
  EXPECT_EQ(paper.dim(), 395);
  EXPECT_EQ(paper.z_cur(), 133);
  EXPECT_EQ(paper.z_goal(), 261);
  EXPECT_EQ(paper.c_cur(), 389);
  EXPECT_EQ(paper.c_goal(), 392);

  torch::manual_seed(0);
  FakeVisionEnv env(5, 64, 1000);
  nn::PointNet2Encoder enc = tiny_encoder();
  FrozenEncoderActorInput input(env.spec(), enc, "tiny.pt");
  EXPECT_EQ(input.name(), "ours");
  EXPECT_EQ(input.dim(), 133 + 2 * 16 + 6);
  const VecStep s = env.reset();
  const torch::Tensor f = input.features(s);
  ASSERT_EQ(f.sizes(), (std::vector<std::int64_t>{5, input.dim()}));
  EXPECT_FALSE(f.requires_grad());
  const auto& L = input.layout();
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::equal(f.slice(1, 0, 133), s.actor_obs));
  EXPECT_TRUE(torch::allclose(f.slice(1, L.z_cur(), L.z_goal()), enc->forward(s.clouds.current),
                              1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(f.slice(1, L.z_goal(), L.c_cur()), enc->forward(s.clouds.goal),
                              1e-5, 1e-6));
  EXPECT_TRUE(torch::equal(f.slice(1, L.c_cur(), L.c_goal()), s.clouds.current_centroid));
  EXPECT_TRUE(torch::equal(f.slice(1, L.c_goal(), L.dim()), s.clouds.goal_centroid));
  const torch::Tensor d = (f.slice(1, L.z_cur(), L.z_goal()) - f.slice(1, L.z_goal(), L.c_cur()))
                              .norm(2, 1);
  EXPECT_TRUE(torch::allclose(input.last_latent_distance(), d));
  const json desc = input.describe();
  EXPECT_EQ(desc["encoder_checkpoint"], "tiny.pt");
  EXPECT_EQ(desc["embedding_dim"], 16);
  EXPECT_EQ(desc["num_points"], 64);
  EXPECT_EQ(desc["encoder_fingerprint"], encoder_fingerprint(enc));
}

TEST(FrozenEncoderInput, GoalEmbeddingsAreComputedOncePerGoal) {
  torch::manual_seed(1);
  FakeVisionEnv env(3, 64, 4);
  FrozenEncoderActorInput input(env.spec(), tiny_encoder(), "tiny.pt");
  VecStep s = env.reset();
  input.features(s);
  EXPECT_EQ(input.goals_encoded(), 3);
  for (int t = 1; t <= 9; ++t) {
    s = env.step(torch::zeros({3, 4}));
    const torch::Tensor f = input.features(s);
    // The cached goal block is the embedding of the goal cloud this step shows.
    torch::NoGradGuard no_grad;
    const auto& L = input.layout();
    EXPECT_TRUE(torch::allclose(f.slice(1, L.z_goal(), L.c_cur()),
                                input.encoder()->forward(s.clouds.goal), 1e-5, 1e-6))
        << "step " << t;
  }
  // Goals changed at steps 4 and 8: three envs each time.
  EXPECT_EQ(env.goal_changes, 6);
  EXPECT_EQ(input.goals_encoded(), 3 + 6);
}

TEST(FrozenEncoderInput, TheEncoderIsBitIdenticalAfterPpoUpdates) {
  torch::manual_seed(2);
  FakeVisionEnv env(6, 64, 5);
  nn::PointNet2Encoder enc = tiny_encoder();
  std::vector<torch::Tensor> before;
  for (const auto& p : enc->parameters()) before.push_back(p.detach().clone());
  for (const auto& b : enc->buffers()) before.push_back(b.detach().clone());
  FrozenEncoderActorInput input(env.spec(), enc, "tiny.pt");
  PpoConfig cfg = ppo_preset("small");
  cfg.policy.actor_hidden = {16};
  cfg.policy.critic_hidden = {16};
  cfg.runner.num_steps_per_env = 8;
  PpoRunner runner(env, input, cfg);
  for (int i = 0; i < 3; ++i) {
    const IterationStats st = runner.iterate();
    ASSERT_TRUE(st.update.finite);
  }
  std::size_t k = 0;
  for (const auto& p : enc->parameters()) {
    EXPECT_FALSE(p.requires_grad());
    EXPECT_TRUE(torch::equal(p, before[k++])) << "parameter " << k;
  }
  for (const auto& b : enc->buffers())
    EXPECT_TRUE(torch::equal(b, before[k++])) << "buffer " << k;  // BatchNorm statistics too
  EXPECT_FALSE(enc->is_training());
}

TEST(FrozenEncoderInput, RejectsAnotherLayoutOrCloudsOfAnotherSize) {
  FakeVisionEnv env(2, 32, 10);  // 32 points for an encoder of 64
  VecEnvSpec teacher = env.spec();
  teacher.actor_layout = "teacher";
  EXPECT_THROW(FrozenEncoderActorInput(teacher, tiny_encoder(), "t.pt"), RunError);
  FrozenEncoderActorInput input(env.spec(), tiny_encoder(), "t.pt");
  try {
    input.features(env.reset());
    FAIL() << "no error";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("64"), std::string::npos) << e.what();
  }
  VecStep no_clouds = env.reset();
  no_clouds.clouds = CloudObs{};
  EXPECT_THROW(input.features(no_clouds), RunError);
}

TEST(FlowFeatures, FlowIsTheAnalyticDisplacementOfAKnownTransform) {
  // Points of an object seen at pose C; the goal pose G. Moving each point by the flow must put
  // it where the same object point sits at G: x + flow = G C^-1 x.
  Rng rng(3);
  const int E = 2, N = 50;
  torch::Tensor rc = torch::zeros({E, 3, 3}, torch::kFloat64), rg = torch::zeros_like(rc);
  torch::Tensor tc = torch::zeros({E, 3}, torch::kFloat64), tg = torch::zeros_like(tc);
  torch::Tensor pts = torch::zeros({E, N, 6});
  torch::Tensor local = torch::rand({E, N, 3}, torch::kFloat64) * 0.06 - 0.03;
  for (int e = 0; e < E; ++e) {
    const Eigen::Matrix3d Rc = so3::random_uniform(rng).toRotationMatrix();
    const Eigen::Matrix3d Rg = so3::random_uniform(rng).toRotationMatrix();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) rc[e][i][j] = Rc(i, j), rg[e][i][j] = Rg(i, j);
    tc[e] = torch::tensor({0.01 * e, -0.39, 0.6}, torch::kFloat64);
    tg[e] = torch::tensor({0.0, -0.4, 0.62}, torch::kFloat64);
  }
  const torch::Tensor world = torch::matmul(local, rc.transpose(1, 2)) + tc.unsqueeze(1);
  const torch::Tensor at_goal = torch::matmul(local, rg.transpose(1, 2)) + tg.unsqueeze(1);
  pts.slice(2, 0, 3).copy_(world);
  torch::Tensor mask = torch::ones({E, N}, torch::kUInt8);
  mask[1].slice(0, 40, N).fill_(0);  // padding rows of env 1
  const torch::Tensor f = flow_features(pts, mask, current_to_goal(rc, tc, rg, tg));
  ASSERT_EQ(f.sizes(), torch::IntArrayRef({E, N, 6}));
  const torch::Tensor moved = world + f.slice(2, 3, 6).to(torch::kFloat64);
  EXPECT_LT((moved - at_goal).abs().max().item<double>(), 1e-6);
  // xyz: centred on the valid rows, their largest coordinate 1.
  for (int e = 0; e < E; ++e) {
    const int valid = e == 0 ? N : 40;
    const torch::Tensor xyz = f[e].slice(0, 0, valid).slice(1, 0, 3);
    EXPECT_LT(xyz.mean(0).abs().max().item<double>(), 1e-5) << e;
    EXPECT_NEAR(xyz.abs().max().item<double>(), 1.0, 1e-6) << e;
  }
  // No valid row: zeros. Wrong shapes: refused.
  const torch::Tensor none = flow_features(pts, torch::zeros({E, N}, torch::kUInt8),
                                           current_to_goal(rc, tc, rg, tg));
  EXPECT_EQ(none.abs().max().item<double>(), 0.0);
  EXPECT_THROW(flow_features(pts, mask.slice(1, 0, 10), current_to_goal(rc, tc, rg, tg)),
               std::invalid_argument);
  EXPECT_THROW(flow_features(pts, mask, torch::eye(4).expand({E + 1, 4, 4})),
               std::invalid_argument);
}

}  // namespace
}  // namespace reorient::learn
