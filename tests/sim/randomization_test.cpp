// Domain randomisation changes what it should: object scale and mass, friction, joint gains,
// action noise and observation noise.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/sim/reorient_env.h"
#include "tests/sim/sim_test_util.h"

namespace reorient {
namespace {

using sim_test::hold_zero;
using sim_test::resting_config;

// Steps holding the open hand; returns the object position.
Eigen::Vector3d settle(const ReorientTask& task, EnvData* env, int steps) {
  const auto a = hold_zero(task);
  for (int s = 0; s < steps; ++s) env->step(task, a.data());
  return env->world().object_position();
}

TEST(Randomization, ObjectScaleIsDrawnPerEnvAndChangesTheShape) {
  TaskConfig c = resting_config();
  c.randomization.object_scale = {0.9, 1.1};
  ReorientTask task(c);
  EnvData a(task, 1), b(task, 2);
  EXPECT_NE(a.object_scale(), b.object_scale());
  for (const EnvData* e : {&a, &b}) {
    EXPECT_GE(e->object_scale(), 0.9);
    EXPECT_LE(e->object_scale(), 1.1);
  }
  // A cube 1.3x larger rests 0.3 half-widths higher on the palm.
  TaskConfig big = resting_config();
  big.randomization.object_scale = {1.3, 1.3};
  ReorientTask task1(resting_config()), task2(big);
  EnvData e1(task1, 3), e2(task2, 3);
  EXPECT_EQ(e2.object_scale(), 1.3);
  const double z1 = settle(task1, &e1, 60).z(), z2 = settle(task2, &e2, 60).z();
  const double half = task1.object_shape().half_extents.z();
  EXPECT_NEAR(z2 - z1, 0.3 * half, 0.35 * half) << "z1 " << z1 << " z2 " << z2;
  EXPECT_GT(z2 - z1, 0.1 * half);
}

TEST(Randomization, ObjectMassScalesTheWeightTheHandCarries) {
  for (double scale : {0.5, 1.5}) {
    TaskConfig c = resting_config();
    c.randomization.object_mass_scale = {scale, scale};
    ReorientTask task(c);
    EnvData env(task, 4);
    const double m = task.object_shape().mass * scale;
    EXPECT_NEAR(env.world().object_mass(), m, 1e-6 * m);
    settle(task, &env, 90);
    // At rest the contacts carry the weight: m g upwards.
    const Eigen::Vector3d f = env.world().object_contact_force();
    EXPECT_NEAR(f.z(), m * 9.81, 0.1 * m * 9.81) << "mass scale " << scale;
  }
}

TEST(Randomization, FrictionDecidesWhetherTheObjectSlidesOnThePalm) {
  // The cube lands from the spawn height on the (not quite level) palm and finger bases: with
  // little friction it slides on into a dip, with the paper's upper bound it stays put.
  double slide[2];
  const double frictions[2] = {0.2, 1.3};
  for (int k = 0; k < 2; ++k) {
    TaskConfig c = resting_config();
    c.randomization.friction = {frictions[k], frictions[k]};
    ReorientTask task(c);
    EnvData env(task, 5);
    const Eigen::Vector3d p0 = settle(task, &env, 20);
    const Eigen::Vector3d p1 = settle(task, &env, 60);
    slide[k] = (p1 - p0).norm();
  }
  EXPECT_GT(slide[0], 0.01) << "friction 0.2 (combined 0.04): " << slide[0];
  EXPECT_LT(slide[1], 0.004) << "friction 1.3 (combined 1.69): " << slide[1];
  EXPECT_GT(slide[0], 4 * slide[1]);
  // The range is a factor on the task's friction: task.friction 0.2 without randomisation is
  // the same world (regression: a reset used to overwrite task.friction with the range's 1.0).
  TaskConfig c = resting_config();
  c.friction = 0.2;
  ReorientTask task(c);
  EnvData env(task, 5);
  const Eigen::Vector3d p0 = settle(task, &env, 20);
  EXPECT_NEAR((settle(task, &env, 60) - p0).norm(), slide[0], 1e-9);
}

// Joint 'j' error after `steps` physics steps toward a 0.5 rad step in its target (no object).
double step_response_error(const RandomizationConfig& dr, int steps) {
  TaskConfig c = resting_config();
  c.randomization = dr;
  ReorientTask task(c);
  EnvData env(task, 6);
  HandWorld& w = env.world();
  w.set_object_enabled(false);
  const HandModel& hand = task.hand();
  const int j = hand.actuated[4];  // a finger's proximal flexion
  Eigen::VectorXd t = Eigen::VectorXd::Zero(hand.num_joints());
  t[j] = std::min(0.5, hand.links[j].upper);
  w.set_targets(t);
  for (int s = 0; s < steps; ++s) w.step();
  return std::abs(t[j] - w.joint_positions()[j]);
}

TEST(Randomization, JointGainsChangeTheStepResponse) {
  // The drive's velocity target is K e / (K dt + D): softer or more damped joints lag, stiffer
  // ones lead (with negligible link inertia only K / D matters).
  RandomizationConfig nominal, soft, damped, stiff;
  soft.stiffness_scale = {0.2, 0.2};
  damped.damping_scale = {5.0, 5.0};
  stiff.stiffness_scale = {3.0, 3.0};
  const double e0 = step_response_error(nominal, 6);
  const double es = step_response_error(soft, 6);
  const double ed = step_response_error(damped, 6);
  const double ek = step_response_error(stiff, 6);
  EXPECT_GT(es, 1.3 * e0) << "nominal " << e0 << " soft " << es;
  EXPECT_GT(ed, 1.3 * e0) << "nominal " << e0 << " damped " << ed;
  EXPECT_LT(ek, 0.7 * e0) << "nominal " << e0 << " stiff " << ek;
}

// The action the env applied to actuated joint i, read back from its target.
double applied_action(const ReorientTask& task, const EnvData& env, int i) {
  const double lo = task.action_lower()[i], hi = task.action_upper()[i];
  return 2 * (env.targets()[task.hand().actuated[i]] - lo) / (hi - lo) - 1;
}

TEST(Randomization, ActionNoiseAndBiasPerturbTheTargets) {
  TaskConfig c = resting_config();
  c.randomization.action_noise_std = 0.05;
  ReorientTask task(c);
  EnvData env(task, 7);
  const std::vector<float> a(task.num_actions(), 0.f);
  double sum = 0, sq = 0;
  int n = 0;
  for (int s = 0; s < 50; ++s) {
    env.step(task, a.data());
    for (int i = 0; i < task.num_actions(); ++i) {
      const double d = applied_action(task, env, i);
      sum += d, sq += d * d, ++n;
    }
  }
  const double mean = sum / n, std = std::sqrt(sq / n - mean * mean);
  EXPECT_NEAR(std, 0.05, 0.01);
  EXPECT_NEAR(mean, 0.0, 0.01);

  // Bias: constant within an episode, re-drawn at reset.
  TaskConfig b = resting_config();
  b.randomization.action_bias_std = 0.05;
  ReorientTask btask(b);
  EnvData benv(btask, 8);
  benv.step(btask, a.data());
  const double first = applied_action(btask, benv, 2);
  EXPECT_GT(std::abs(first), 1e-4);
  for (int s = 0; s < 5; ++s) benv.step(btask, a.data());
  EXPECT_NEAR(applied_action(btask, benv, 2), first, 1e-9);
  benv.reset(btask);
  benv.step(btask, a.data());
  EXPECT_GT(std::abs(applied_action(btask, benv, 2) - first), 1e-4);
}

TEST(Randomization, ObservationNoiseOnlyOnTheActor) {
  TaskConfig c = resting_config();
  c.randomization.obs_noise_std = 0.01;
  ReorientTask task(c);
  EnvData env(task, 9);
  const ObsLayout& teacher = teacher_layout();
  std::vector<float> clean(teacher.size()), noisy(teacher.size()), again(teacher.size());
  env.observe(task, teacher, clean.data(), false);
  env.observe(task, teacher, noisy.data(), true);
  env.observe(task, teacher, again.data(), false);
  double sq = 0;
  for (int i = 0; i < teacher.size(); ++i)
    sq += double(noisy[i] - clean[i]) * (noisy[i] - clean[i]);
  EXPECT_NEAR(std::sqrt(sq / teacher.size()), 0.01, 0.003);
  EXPECT_EQ(clean, again);  // noise-free reads are untouched by the noisy one

  // Bias: the same offset on every read of one episode.
  TaskConfig b = resting_config();
  b.randomization.obs_bias_std = 0.01;
  ReorientTask btask(b);
  EnvData benv(btask, 10);
  std::vector<float> c1(teacher.size()), n1(teacher.size()), n2(teacher.size());
  benv.observe(btask, teacher, c1.data(), false);
  benv.observe(btask, teacher, n1.data(), true);
  benv.observe(btask, teacher, n2.data(), true);
  EXPECT_EQ(n1, n2);
  EXPECT_NE(n1, c1);
}

TEST(Randomization, PaperPresetIsValidAndDrawsWithinRanges) {
  TaskConfig c = resting_config();
  c.randomization = paper_randomization();
  ReorientTask task(c);
  for (int seed = 0; seed < 4; ++seed) {
    EnvData env(task, seed);
    EXPECT_GE(env.object_scale(), 0.95);
    EXPECT_LE(env.object_scale(), 1.05);
    const double m = env.world().object_mass() / task.object_shape().mass;
    EXPECT_GE(m, 0.5 - 1e-6);
    EXPECT_LE(m, 1.5 + 1e-6);
  }
  RandomizationConfig bad;
  bad.friction = {1.2, 0.8};
  try {
    bad.validate("config.task.randomization");
    FAIL() << "accepted lo > hi";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "config.task.randomization.friction");
  }
}

}  // namespace
}  // namespace reorient
