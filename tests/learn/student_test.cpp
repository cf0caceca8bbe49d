#include "engine/learn/distillation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "engine/learn/checkpoint.h"
#include "engine/learn/ppo_runner.h"
#include "engine/learn/student_policy.h"
#include "tests/memory_context.h"

namespace reorient::learn {
namespace {

namespace fs = std::filesystem;
using test::MemoryContext;

// A network small enough for the toy clouds below (rows within ~0.1 of each other).
StudentNetConfig toy_net() {
  StudentNetConfig c;
  c.stages = {{0.5, 0.05, 8, {6, 8, 16}}, {1.0, 0.2, 8, {19, 16, 16}}};
  c.final_mlp = {19, 16, 16};
  c.actor_hidden = {32};
  c.init_std = 0.3;
  c.goal_offset = {0.3, 0.0, 0.0};
  return c;
}

// A toy env with clouds: the state s (4 per env) moves by the action (s[0:2] += 0.2 a) plus a
// seeded drift; the current block shows points placed by s, some rows masked out; the goal block
// is fixed. The teacher reads the privileged observation [s, 1, 0]. Episodes time out after 10
// steps. It records the actions it was stepped with and can save its state (ResumableEnv).
class CloudToyEnv : public VecEnv, public ResumableEnv {
 public:
  static constexpr int kRows = 12;
  explicit CloudToyEnv(int n, std::uint64_t seed = 3) : n_(n), seed_(seed) {}
  VecEnvSpec spec() const override { return {n_, 2, 4, 6, "toy_proprio", "toy_critic"}; }
  VecStep reset() override {
    s_ = torch::zeros({n_, 4});
    t_ = torch::zeros({n_}, torch::kInt64);
    tick_ = 0;
    return observe(torch::zeros({n_}), {});
  }
  VecStep step(const torch::Tensor& a) override {
    received.push_back(a.clone());
    const torch::Tensor ac = a.clamp(-1, 1);
    ++tick_;
    s_.narrow(1, 0, 2).add_(0.2 * ac);
    // A drift that depends only on (seed, tick): the same after a resume.
    const torch::Tensor drift =
        torch::sin(torch::arange(n_ * 4, torch::kFloat32).view({n_, 4}) * 0.37 +
                   static_cast<double>(tick_ + seed_));
    s_.add_(0.05 * drift);
    t_ += 1;
    const torch::Tensor reward = -s_.narrow(1, 0, 2).pow(2).sum(1);
    std::vector<FinishedEpisode> fin;
    const torch::Tensor done = t_.ge(10);
    for (int e = 0; e < n_; ++e)
      if (done[e].item<bool>()) {
        FinishedEpisode f;
        f.length = 10;
        fin.push_back(f);
        s_[e].zero_();
        t_[e] = 0;
      }
    VecStep out = observe(reward, std::move(fin));
    out.truncated = done;
    return out;
  }
  json save_state() const override {
    std::vector<float> s(s_.data_ptr<float>(), s_.data_ptr<float>() + s_.numel());
    std::vector<std::int64_t> t(t_.data_ptr<std::int64_t>(), t_.data_ptr<std::int64_t>() + n_);
    return {{"s", s}, {"t", t}, {"tick", tick_}};
  }
  void load_state(const json& j) override {
    s_ = torch::tensor(j.at("s").get<std::vector<float>>()).view({n_, 4});
    t_ = torch::tensor(j.at("t").get<std::vector<std::int64_t>>());
    tick_ = j.at("tick").get<int>();
  }
  std::vector<torch::Tensor> received;

 private:
  VecStep observe(torch::Tensor reward, std::vector<FinishedEpisode> fin) {
    VecStep v;
    v.actor_obs = s_.clone();
    v.critic_obs = torch::cat({s_, torch::ones({n_, 1}), torch::zeros({n_, 1})}, 1);
    v.reward = reward;
    v.terminated = torch::zeros({n_}, torch::kBool);
    v.truncated = torch::zeros({n_}, torch::kBool);
    v.finished = std::move(fin);
    // Current rows: a small grid moved by s (so the cloud carries the state); the last 3 masked.
    const torch::Tensor grid =
        torch::linspace(-0.05, 0.05, kRows).view({1, kRows, 1}).expand({n_, kRows, 3}) *
        torch::tensor({1.0f, 0.5f, -0.3f}).view({1, 1, 3});
    const torch::Tensor xyz = grid + 0.05 * s_.narrow(1, 0, 3).unsqueeze(1);
    const torch::Tensor rgb = torch::full({n_, kRows, 3}, 0.5f);
    v.clouds.current = torch::cat({xyz, rgb}, 2);
    v.clouds.current_mask = torch::ones({n_, kRows}, torch::kUInt8);
    v.clouds.current_mask.narrow(1, kRows - 3, 3).zero_();
    v.clouds.goal = torch::cat({grid.flip(1), rgb}, 2);
    v.clouds.current_centroid = torch::zeros({n_, 3});
    v.clouds.goal_centroid = torch::zeros({n_, 3});
    v.clouds.goal_version = torch::zeros({n_}, torch::kInt64);
    return v;
  }
  int n_;
  std::uint64_t seed_;
  torch::Tensor s_, t_;
  int tick_ = 0;
};

// A fixed linear teacher of the privileged observation.
TeacherFn linear_teacher() {
  const torch::Tensor w = torch::tensor({{-0.8f, 0.3f, 0.0f, 0.5f, 0.2f, 0.0f},
                                         {0.1f, -0.9f, 0.4f, 0.0f, -0.1f, 0.0f}});
  return [w](const torch::Tensor& critic) { return critic.matmul(w.t()); };
}

DistillationConfig toy_distill(int iterations) {
  DistillationConfig c;
  c.num_steps_per_env = 8;
  c.num_learning_epochs = 5;
  c.learning_rate = 3e-3;
  c.iterations = iterations;
  c.save_interval = 1;
  c.seed = 7;
  return c;
}

StudentPolicy toy_student(std::uint64_t seed = 11) {
  torch::manual_seed(seed);
  return StudentPolicy(4, 2, toy_net());
}

TEST(Student, CompactionPutsValidRowsFirstAndCopiesTheFirstOverThePadding) {
  const torch::Tensor p = torch::arange(12, torch::kFloat32).view({1, 6, 2});
  const torch::Tensor m = torch::tensor({{0, 1, 0, 1, 1, 0}}, torch::kUInt8);
  const torch::Tensor c = compact_valid_rows(p, m);
  // Valid rows 1, 3, 4 in order, then three copies of row 1.
  const torch::Tensor want =
      torch::tensor({2.f, 3.f, 6.f, 7.f, 8.f, 9.f, 2.f, 3.f, 2.f, 3.f, 2.f, 3.f}).view({1, 6, 2});
  EXPECT_TRUE(torch::equal(c, want)) << c;
  // No valid row: unchanged.
  EXPECT_TRUE(torch::equal(compact_valid_rows(p, torch::zeros({1, 6}, torch::kUInt8)), p));
}

// The paper's requirement: padding rows must not change the output -- whatever they hold and
// wherever they sit among the current block's rows.
TEST(Student, PaddingRowsDoNotChangeTheOutput) {
  StudentPolicy s = toy_student();
  torch::manual_seed(1);
  const int R = 24;
  torch::Tensor pts = torch::rand({2, R, 6}) * 0.1;
  torch::Tensor mask = torch::ones({2, R}, torch::kUInt8);
  mask.narrow(1, 5, 4).zero_();   // padding inside the current block
  mask.narrow(1, 20, 4).zero_();  // and at its end
  torch::NoGradGuard ng;
  const torch::Tensor d0 = s->descriptor(pts, mask);
  // Other padding values.
  torch::Tensor garbage = pts.clone();
  garbage.narrow(1, 5, 4).uniform_(-5, 5);
  garbage.narrow(1, 20, 4).fill_(1e3);
  EXPECT_TRUE(torch::equal(s->descriptor(garbage, mask), d0));
  // The padding rows moved elsewhere (the valid rows keep their order).
  const torch::Tensor valid = torch::nonzero(mask[0]).squeeze(1);
  torch::Tensor moved = torch::zeros_like(pts);
  torch::Tensor moved_mask = torch::zeros_like(mask);
  for (int b = 0; b < 2; ++b) {
    moved[b].narrow(0, 8, valid.size(0)).copy_(pts[b].index_select(0, valid));
    moved_mask[b].narrow(0, 8, valid.size(0)).fill_(1);
  }
  EXPECT_TRUE(torch::equal(s->descriptor(moved, moved_mask), d0));
  // A valid row does change it (the check can fail).
  torch::Tensor other = pts.clone();
  other[0][2][0] += 0.03;
  EXPECT_FALSE(torch::allclose(s->descriptor(other, mask)[0], d0[0]));
}

TEST(Student, TheFusedCloudPlacesTheGoalBlockAtItsOffset) {
  CloudToyEnv env(2);
  const VecStep v = env.reset();
  const StudentCloud c = student_cloud(v.clouds, {0.0, 0.0, 0.5}, {0.3, 0.0, 0.0});
  ASSERT_EQ(c.points.sizes(), (std::vector<std::int64_t>{2, 2 * CloudToyEnv::kRows, 6}));
  const torch::Tensor cur = c.points.narrow(1, 0, CloudToyEnv::kRows);
  const torch::Tensor goal = c.points.narrow(1, CloudToyEnv::kRows, CloudToyEnv::kRows);
  EXPECT_TRUE(torch::allclose(cur.select(2, 2), v.clouds.current.select(2, 2) - 0.5));
  EXPECT_TRUE(torch::allclose(goal.select(2, 0), v.clouds.goal.select(2, 0) + 0.3));
  EXPECT_EQ(c.mask.narrow(1, CloudToyEnv::kRows, CloudToyEnv::kRows).sum().item<int>(),
            2 * CloudToyEnv::kRows);
  EXPECT_EQ(c.mask.narrow(1, 0, CloudToyEnv::kRows).sum().item<int>(),
            2 * (CloudToyEnv::kRows - 3));
  VecStep none;
  EXPECT_THROW(student_cloud(none.clouds, {0, 0, 0}, {0, 0, 0}), RunError);
}

TEST(Student, ConfigChecksNameTheField) {
  StudentNetConfig c = toy_net();
  c.final_mlp[0] = 20;
  try {
    c.validate("config.student");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "config.student.final_mlp[0]");
  }
  c = toy_net();
  c.stages[1].mlp[0] = 18;
  try {
    c.validate("config.student");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "config.student.stages[1].mlp[0]");
  }
  EXPECT_NO_THROW(student_preset(Preset::kPaper).validate("p"));
  EXPECT_NO_THROW(student_preset(Preset::kSmall).validate("s"));
}

// The paper's network on 2048 rows, counted by hand: SA1 512 centres x 64 x (6*64 + 64*128),
// SA2 128 x 64 x (131*192 + 192*256), SA3 128 x 64 x (259*256 + 256*256), the final MLP on 128
// points, the actor (133 + 256) -> 512 -> 256 -> 128 -> 20.
TEST(Student, MultiplyAddsMatchAHandCount) {
  const std::int64_t sa = 512LL * 64 * (6 * 64 + 64 * 128) + 128LL * 64 * (131 * 192 + 192 * 256) +
                          128LL * 64 * (259 * 256 + 256 * 256);
  const std::int64_t fin = 128LL * (259 * 256 + 256 * 256);
  const std::int64_t actor = 389LL * 512 + 512 * 256 + 256 * 128 + 128 * 20;
  EXPECT_EQ(student_macs(student_preset(Preset::kPaper), 2048), sa + fin + actor);
  EXPECT_EQ(sa + fin + actor, 1986991104LL);
}

TEST(Student, TeacherMixIsLinearOverItsIterations) {
  TeacherMixConfig m{1.0, 0.0, 10};
  EXPECT_DOUBLE_EQ(m.at(0), 1.0);
  EXPECT_DOUBLE_EQ(m.at(5), 0.5);
  EXPECT_DOUBLE_EQ(m.at(20), 0.0);
  EXPECT_DOUBLE_EQ((TeacherMixConfig{0.3, 0.7, 0}).at(0), 0.7);
}

// DAgger: the envs are stepped with the student's own (sampled) actions, not the teacher's; the
// teacher only labels. With teacher_mix 1 they are the teacher's.
TEST(Student, DaggerStepsTheEnvsWithTheStudentsActions) {
  {
    CloudToyEnv env(4);
    DistillationRunner runner(env, linear_teacher(), toy_student(), toy_distill(1), {0, 0, 0});
    runner.iterate();
    ASSERT_EQ(env.received.size(), 8u);
    const torch::Tensor sent = torch::stack(env.received);
    EXPECT_TRUE(torch::equal(sent, runner.last_sent_actions()));
    EXPECT_GT((sent - runner.last_labels()).abs().mean().item<double>(), 0.05);
    // The labels are the teacher's answers in the states the student visited: at the step
    // after the first, those states depend on the student's actions.
  }
  {
    CloudToyEnv env(4);
    DistillationConfig c = toy_distill(1);
    c.teacher_mix = {1.0, 1.0, 0};
    DistillationRunner runner(env, linear_teacher(), toy_student(), c, {0, 0, 0});
    runner.iterate();
    EXPECT_TRUE(torch::equal(torch::stack(env.received), runner.last_labels()));
  }
}

// The loss moves the student's mean onto a fixed linear teacher (the only supervision), and the
// NLL trains the std down where MSE leaves it alone.
TEST(Student, TheLossDrivesTheStudentTowardsALinearTeacher) {
  for (DistillLoss loss : {DistillLoss::kNll, DistillLoss::kMse}) {
    CloudToyEnv env(16);
    DistillationConfig c = toy_distill(40);
    c.loss = loss;
    DistillationRunner runner(env, linear_teacher(), toy_student(), c, {0, 0, 0});
    const DistillStats first = runner.iterate();
    DistillStats last = first;
    for (int i = 1; i < 40; ++i) last = runner.iterate();
    EXPECT_LT(last.action_mse, 0.1 * first.action_mse)
        << enum_name(loss) << ": " << first.action_mse << " -> " << last.action_mse;
    if (loss == DistillLoss::kNll) {
      EXPECT_LT(last.action_std, 0.8 * 0.3);
    } else {
      EXPECT_NEAR(last.action_std, 0.3, 1e-6);
    }
  }
}

TEST(Student, ResumeGivesTheSameNextLoss) {
  const fs::path root = fs::temp_directory_path() / "reorient_student_resume";
  MemoryContext full(root / "full");
  double want = 0;
  {
    CloudToyEnv env(4);
    DistillationRunner runner(env, linear_teacher(), toy_student(), toy_distill(3), {0, 0, 0});
    ASSERT_TRUE(runner.train(full, "policy.pt", [&](const DistillStats& s) { want = s.loss; }));
  }
  MemoryContext first(root / "first");
  {
    CloudToyEnv env(4);
    DistillationRunner runner(env, linear_teacher(), toy_student(), toy_distill(2), {0, 0, 0});
    ASSERT_TRUE(runner.train(first));
  }
  MemoryContext second(root / "second");
  second.resume = root / "first" / "policy.pt";
  double got = -1;
  {
    CloudToyEnv env(4, /*seed=*/3);
    // Another init: the weights must come from the checkpoint.
    DistillationRunner runner(env, linear_teacher(), toy_student(99), toy_distill(3), {0, 0, 0});
    ASSERT_TRUE(runner.train(second, "policy.pt", [&](const DistillStats& s) { got = s.loss; }));
    EXPECT_EQ(runner.iteration(), 3);
  }
  EXPECT_EQ(got, want);
  // The checkpoint loads back as a student for evaluation.
  json meta;
  StudentPolicy s = load_student(root / "second" / "policy.pt", &meta);
  EXPECT_EQ(meta["format"], kStudentCheckpointFormat);
  EXPECT_EQ(meta["iteration"], 3);
  EXPECT_EQ(s->proprio_dim(), 4);
  // A student of another architecture does not resume from it.
  StudentNetConfig wide = toy_net();
  wide.actor_hidden = {64};
  CloudToyEnv env(4);
  DistillationRunner other(env, linear_teacher(), StudentPolicy(4, 2, wide), toy_distill(3),
                           {0, 0, 0});
  EXPECT_THROW(other.load(root / "second" / "policy.pt"), RunError);
}

}  // namespace
}  // namespace reorient::learn
