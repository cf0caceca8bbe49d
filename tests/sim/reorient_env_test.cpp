#include "engine/sim/reorient_env.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>
#include <cmath>

#include "engine/core/error.h"
#include "engine/core/stats.h"
#include "engine/sim/env_pool.h"
#include "engine/sim/goal_curriculum.h"
#include "engine/geometry/so3.h"
#include "tests/sim/sim_test_util.h"

namespace reorient {
namespace {

using sim_test::hold_zero;
using sim_test::resting_config;

TEST(ReorientEnv, ObjectRestingOnThePalmStaysWithin5mmFor2s) {
  ReorientTask task(resting_config());
  EnvData env(task, 1);
  const auto a = hold_zero(task);
  for (int s = 0; s < 60; ++s) ASSERT_FALSE(env.step(task, a.data()).terminated);  // settle 1 s
  const Eigen::Vector3d settled = env.world().object_position();
  EXPECT_LT((settled - task.p_ref()).norm(), 0.03) << settled.transpose();
  EXPECT_GT(env.world().object_contacts(), 0);
  double drift = 0;
  for (int s = 0; s < 120; ++s) {
    env.step(task, a.data());
    drift = std::max(drift, (env.world().object_position() - settled).norm());
  }
  EXPECT_LT(drift, 0.005);
}

TEST(ReorientEnv, SidewaysHandDropsTheObjectAndTheEpisodeTerminates) {
  TaskConfig c = resting_config();
  c.palm_roll = 1.5707963;
  ReorientTask task(c);
  EnvData env(task, 2);
  const auto a = hold_zero(task);
  bool terminated = false;
  for (int s = 0; s < 120 && !terminated; ++s) terminated = env.step(task, a.data()).terminated;
  EXPECT_TRUE(terminated);
  EXPECT_GE((env.world().object_position() - task.p_ref()).norm(), c.fall_dist);
}

TEST(ReorientEnv, CubeSetDownOnAPalmTilted17DegreesStays) {
  // Spawned 1.5 mm above the palm (no drop), the cube rests on a palm rolled 0.3 rad with the
  // default friction: contact holds it (with the default 4 cm drop the impact can spin it over
  // the thumb base and off the hand whatever the friction: rolling, not sliding).
  TaskConfig c = resting_config();
  c.palm_roll = 0.3;
  c.spawn_height = 0.031;
  ReorientTask task(c);
  EnvData env(task, 1);
  const auto a = hold_zero(task);
  for (int s = 0; s < 60; ++s) ASSERT_FALSE(env.step(task, a.data()).terminated) << s;
  const Eigen::Vector3d settled = env.world().object_position();
  double drift = 0;
  for (int s = 0; s < 120; ++s) {
    ASSERT_FALSE(env.step(task, a.data()).terminated) << s;
    drift = std::max(drift, (env.world().object_position() - settled).norm());
  }
  EXPECT_LT(drift, 0.005);
  EXPECT_GT(env.world().object_contacts(), 0);
}

TEST(ReorientEnv, RandomActionsKeepLimitsFiniteAndBounded) {
  TaskConfig c;
  ReorientTask task(c);
  EnvData env(task, 3);
  Rng rng(5);
  std::vector<float> a(task.num_actions());
  const HandModel& hand = task.hand();
  double max_qd = 0, max_violation = 0;
  for (int s = 0; s < 10000; ++s) {
    for (auto& x : a) x = float(rng.uniform(-1, 1));
    env.step_auto(task, a.data());
    const Eigen::VectorXd q = env.world().joint_positions(), qd = env.world().joint_velocities();
    ASSERT_TRUE(q.allFinite() && qd.allFinite()) << "step " << s;
    ASSERT_TRUE(env.world().object_position().allFinite()) << "step " << s;
    for (int j = 0; j < 24; ++j)
      max_violation = std::max({max_violation, hand.links[j].lower - q[j], q[j] - hand.links[j].upper});
    max_qd = std::max(max_qd, qd.cwiseAbs().maxCoeff());
    ASSERT_LT(env.world().object_linear_velocity().norm(), 20.0) << "step " << s;
  }
  EXPECT_LT(max_violation, 0.1);
  EXPECT_LT(max_qd, 100.0);
}

TEST(ReorientEnv, RewardSuccessGoalResamplingTimeoutAndTermination) {
  TaskConfig c = resting_config();
  c.success_tolerance = 0.1;
  c.max_consecutive_success = 5;
  c.episode_length = 7;
  ReorientTask task(c);
  Eigen::VectorXf act = Eigen::VectorXf::Constant(20, 0.5f);
  const Eigen::Quaterniond id = Eigen::Quaterniond::Identity();
  const Eigen::Quaterniond off(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()));
  auto t = task.reward(task.p_ref() + Eigen::Vector3d(0.01, 0, 0), off, id, act);
  EXPECT_NEAR(t.rot_dist, 1.0, 1e-9);
  EXPECT_NEAR(t.reward, -10 * 0.01 + 1 / 1.1 - 0.0002 * 20 * 0.25, 1e-6);
  EXPECT_FALSE(t.success);
  t = task.reward(task.p_ref(), id, off * Eigen::Quaterniond(Eigen::AngleAxisd(-0.95, Eigen::Vector3d::UnitZ())), act);
  EXPECT_TRUE(t.success);
  EXPECT_NEAR(t.reward, 1 / (0.05 + 0.1) + 250 - 0.0002 * 20 * 0.25, 1e-6);
  t = task.reward(task.p_ref() + Eigen::Vector3d(0, 0, -0.25), off, id, act);
  EXPECT_TRUE(t.fell);

  EnvData env(task, 4);
  const auto a = hold_zero(task);
  // Success: goal set to the object's orientation -> bonus, new goal, counter restarts.
  env.step(task, a.data());
  env.set_goal(env.world().object_rotation());
  const StepInfo s1 = env.step(task, a.data());
  EXPECT_TRUE(s1.success);
  EXPECT_EQ(s1.successes, 1);
  EXPECT_EQ(s1.episode_steps, 0);
  EXPECT_GT(s1.reward, 200);
  EXPECT_GT(so3::geodesic(env.goal(), env.world().object_rotation()), 1e-3);
  // Time-out after episode_length steps without success.
  env.set_goal(env.world().object_rotation() * off);
  StepInfo s;
  for (int i = 0; i < c.episode_length; ++i) s = env.step(task, a.data());
  EXPECT_TRUE(s.truncated);
  EXPECT_FALSE(s.terminated);
  // The success cap ends the episode.
  env.reset(task);
  for (int i = 0; i < 5; ++i) {
    env.set_goal(env.world().object_rotation());
    s = env.step(task, a.data());
  }
  EXPECT_EQ(s.successes, 5);
  EXPECT_TRUE(s.truncated);
  // Termination when the object is teleported 0.3 m away.
  env.reset(task);
  env.world().set_state(env.world().joint_positions(), Eigen::VectorXd::Zero(24),
                        task.p_ref() + Eigen::Vector3d(0.3, 0, 0), id, Eigen::Vector3d::Zero(),
                        Eigen::Vector3d::Zero());
  s = env.step_auto(task, a.data());
  EXPECT_TRUE(s.terminated);
  EXPECT_EQ(env.episode_steps(), 0);  // auto-reset
  EXPECT_LT((env.world().object_position() - task.default_object_pos()).norm(), 0.05);
}

TEST(ReorientEnv, RelativeGoalsLieInTheirAngleRangeAboutTheirAxis) {
  TaskConfig c = resting_config();
  c.goal_sampling = GoalSampling::kRelative;
  c.goal_angle = {0.4, 0.8};
  ReorientTask task(c);
  Rng rng(11);
  const Eigen::Quaterniond from(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  for (int i = 0; i < 200; ++i) {
    const double d = so3::geodesic(from, task.sample_goal(rng, from));
    ASSERT_GE(d, 0.4 - 1e-9);
    ASSERT_LE(d, 0.8 + 1e-9);
  }
  // About the world z axis only: the relative rotation's axis is +-z.
  TaskConfig cz = c;
  cz.goal_axis = GoalAxis::kZ;
  ReorientTask task_z(cz);
  int negative = 0;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Quaterniond g = task_z.sample_goal(rng, from);
    Eigen::Vector3d axis;
    double angle;
    so3::to_axis_angle(g * from.conjugate(), &axis, &angle);
    ASSERT_NEAR(std::abs(axis.z()), 1.0, 1e-9);
    negative += axis.z() < 0;
  }
  EXPECT_GT(negative, 20);
  EXPECT_LT(negative, 80);
  // At reset the goal is drawn relative to the spawn orientation (identity here).
  EnvData env(task, 3);
  const double d = so3::geodesic(Eigen::Quaterniond::Identity(), env.goal());
  EXPECT_GE(d, 0.4 - 1e-9);
  EXPECT_LE(d, 0.8 + 1e-9);
  // The range is validated.
  TaskConfig bad = c;
  bad.goal_angle = {1.0, 0.5};
  EXPECT_THROW(ReorientTask{bad}, ConfigError);
}

// "uniform" goals follow the Haar measure on SO(3): the angle from any fixed orientation has
// CDF (theta - sin theta) / pi (Kolmogorov-Smirnov at 1 %); IsaacLab's sampler does not, which
// the same check must see.
TEST(ReorientEnv, UniformGoalsFollowTheHaarMeasure) {
  const auto haar = [](double t) { return (t - std::sin(t)) / 3.14159265358979; };
  TaskConfig c = resting_config();
  const Eigen::Quaterniond from(Eigen::AngleAxisd(1.1, Eigen::Vector3d(0, 1, 1).normalized()));
  const int n = 4000;
  auto angles = [&](GoalSampling g) {
    c.goal_sampling = g;
    ReorientTask task(c);
    Rng rng(5);
    std::vector<double> a;
    for (int i = 0; i < n; ++i) a.push_back(so3::geodesic(from, task.sample_goal(rng, from)));
    return a;
  };
  const double critical = 1.63 / std::sqrt(static_cast<double>(n));
  EXPECT_LT(stats::ks_statistic(angles(GoalSampling::kUniform), haar), critical);
  EXPECT_GT(stats::ks_statistic(angles(GoalSampling::kIsaacLab), haar), critical);
}

// Why the curriculum's easy stages reset the object to the identity: a relative goal is drawn
// from the orientation the object is spawned in, and a cube spawned anywhere (IsaacLab's reset)
// falls 4 cm onto the palm and tumbles onto a face, so that orientation is not the one it ends in;
// an upright cube lands upright (measured: 0.46 rad on average, up to 0.88, against 0.17 rad the
// same every time). Measured with the hand held open for 1 s after reset.
/// The geodesic turn of the object between its spawn orientation and 1 s later, hand held open,
/// for every one of 24 envs that kept it.
std::vector<double> turn_on_landing(ResetRotation reset, const std::string& object = "rubiks_cube") {
    EnvPoolConfig pc;
    pc.num_envs = 24;
    pc.seed = 3;
    pc.task = resting_config();
    pc.task.object = object;
    pc.task.object_reset_rotation = reset;
    pc.task.goal_sampling = GoalSampling::kRelative;
    pc.task.goal_angle = {0.0, 0.0};  // the goal is the spawn orientation
    EnvPool pool(pc);
    pool.reset();
    const auto a = hold_zero(pool.task());
    std::vector<double> turn;
    for (int i = 0; i < pc.num_envs; ++i) {
      EnvData& env = pool.env(i);
      const Eigen::Quaterniond spawn = env.goal();
      bool fell = false;
      for (int s = 0; s < 60 && !fell; ++s) fell = env.step(pool.task(), a.data()).terminated;
      if (!fell) turn.push_back(so3::geodesic(spawn, env.world().object_rotation()));
    }
    return turn;
}

TEST(ReorientEnv, ACubeSpawnedAnywhereTumblesOnLandingAnUprightOneDoesNot) {
  const std::vector<double> upright = turn_on_landing(ResetRotation::kIdentity);
  const std::vector<double> anywhere = turn_on_landing(ResetRotation::kIsaacLab);
  ASSERT_EQ(upright.size(), 24u);
  ASSERT_GE(anywhere.size(), 12u);
  const double upright_max = *std::max_element(upright.begin(), upright.end());
  const double upright_mean = stats::mean(upright), anywhere_mean = stats::mean(anywhere);
  std::printf("turn on landing (rad): upright mean %.3f max %.3f; spawned anywhere mean %.3f "
              "max %.3f (%zu of 24 stayed on the hand)\n", upright_mean, upright_max,
              anywhere_mean, *std::max_element(anywhere.begin(), anywhere.end()),
              anywhere.size());
  EXPECT_LT(upright_max, 0.2);  // it settles into the palm's slope, the same way every time
  EXPECT_GT(anywhere_mean, 2 * upright_mean);
  EXPECT_GT(*std::max_element(anywhere.begin(), anywhere.end()), 0.6);
}

// Not every object lands as spawned upright, which the curriculum's easy stages (relative goals
// from the spawn orientation) rely on: the can does, as the cube; a peach rolls, a pear falls
// onto its side.
TEST(ReorientEnv, WhichBenchmarkObjectsLandAsSpawnedUpright) {
  auto mean_turn = [](const std::string& object) {
    const std::vector<double> t = turn_on_landing(ResetRotation::kIdentity, object);
    EXPECT_EQ(t.size(), 24u) << object;
    std::printf("%s: turns %.3f rad on landing upright\n", object.c_str(), stats::mean(t));
    return stats::mean(t);
  };
  EXPECT_LT(mean_turn("tuna_can"), 0.2);
  EXPECT_GT(mean_turn("peach"), 0.5);
  EXPECT_GT(mean_turn("pear"), 1.5);
}

// The curriculum moves one stage on exactly when an evaluation reaches the stage's threshold,
// never past the task's own goals, and its state survives a checkpoint round trip.
TEST(GoalCurriculum, AdvancesExactlyAtTheThresholdAndRestoresItsStage) {
  GoalCurriculumConfig cfg;
  GoalStage a;  // relative about z, 0.2-0.4 rad
  a.advance_at = 0.8;
  GoalStage b;
  b.goal_axis = GoalAxis::kRandom;
  b.goal_angle = {0.0, 1.0};
  b.advance_at = 0.5;
  cfg.stages = {a, b};
  TaskConfig task = resting_config();
  task.goal_sampling = GoalSampling::kIsaacLab;
  task.object_reset_rotation = ResetRotation::kIsaacLab;
  GoalCurriculum cur(cfg, task);
  ASSERT_TRUE(cur.enabled());
  EXPECT_EQ(cur.final_stage(), 2);
  EXPECT_EQ(cur.goals().sampling, GoalSampling::kRelative);
  EXPECT_EQ(cur.goals().axis, GoalAxis::kZ);
  EXPECT_EQ(cur.goals().reset, ResetRotation::kIdentity);  // a stage's default
  EXPECT_EQ(cur.goals_of(2).reset, ResetRotation::kIsaacLab);  // the task's
  EXPECT_FALSE(cur.observe(0.79));
  EXPECT_FALSE(cur.observe(std::nan("")));
  EXPECT_EQ(cur.stage(), 0);
  EXPECT_TRUE(cur.observe(0.8));  // at the threshold
  EXPECT_EQ(cur.stage(), 1);
  EXPECT_EQ(cur.goals().angle, (std::array<double, 2>{0.0, 1.0}));
  EXPECT_FALSE(cur.observe(0.49));
  const json mid = cur.state();
  EXPECT_TRUE(cur.observe(1.0));  // one stage per evaluation
  EXPECT_TRUE(cur.at_final());
  EXPECT_EQ(cur.goals(), GoalDistribution::of(task));
  EXPECT_FALSE(cur.observe(1.0));  // nothing after the final stage
  EXPECT_EQ(cur.stage(), 2);
  EXPECT_DOUBLE_EQ(cur.advance_at(), 0.0);

  GoalCurriculum again(cfg, task);
  again.restore(mid, "policy.pt");
  EXPECT_EQ(again.stage(), 1);
  // Another curriculum's state, or a damaged one, is refused naming the file.
  GoalCurriculumConfig other = cfg;
  other.stages.pop_back();
  GoalCurriculum third(other, task);
  try {
    third.restore(mid, "runs/x/policy.pt");
    ADD_FAILURE() << "restored another curriculum's state";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("runs/x/policy.pt"), std::string::npos) << e.what();
  }
  EXPECT_THROW(third.restore(json{{"stage", "one"}}, "p.pt"), RunError);
  // A stage's range is validated where it is read.
  EXPECT_THROW(config::parse<GoalStage>(json{{"goal_angle", {1.0, 0.5}}}, "config.stage"),
               ConfigError);
}

// With patience, a stage that stops improving is left after that many evaluations without a
// new best, however far below its threshold; the count survives a checkpoint round trip.
TEST(GoalCurriculum, PatienceMovesOnFromAPlateau) {
  GoalCurriculumConfig cfg;
  GoalStage a;
  a.advance_at = 0.9;
  a.patience = 2;
  GoalStage b;  // no patience: only its threshold
  b.advance_at = 0.9;
  cfg.stages = {a, b};
  TaskConfig task = resting_config();
  GoalCurriculum cur(cfg, task);
  EXPECT_FALSE(cur.observe(0.5));   // best 0.5
  EXPECT_FALSE(cur.observe(0.6));   // new best: the count restarts
  EXPECT_FALSE(cur.observe(0.55));  // 1 without a new best
  const json saved = cur.state();
  EXPECT_FALSE(cur.reason().size());
  EXPECT_TRUE(cur.observe(0.6));    // 2 (equal is not better): moves on
  EXPECT_EQ(cur.reason(), "patience");
  EXPECT_EQ(cur.stage(), 1);
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(cur.observe(0.1));  // stage 1 has no patience
  EXPECT_TRUE(cur.observe(0.95));
  EXPECT_EQ(cur.reason(), "threshold");
  GoalCurriculum again(cfg, task);
  again.restore(saved, "policy.pt");
  EXPECT_TRUE(again.observe(0.58));  // the count was restored with the stage
  EXPECT_THROW(config::parse<GoalStage>(json{{"patience", -1}}, "config.stage"), ConfigError);
}

// The pool's goals change with the curriculum: an env's next goal is drawn from the new
// distribution (here the identity ("relative" by 0 rad) and then any orientation).
TEST(GoalCurriculum, ThePoolDrawsItsNextGoalsFromTheNewStage) {
  EnvPoolConfig pc;
  pc.num_envs = 3;
  pc.task = resting_config();
  pc.task.goal_sampling = GoalSampling::kRelative;
  pc.task.goal_angle = {0.0, 0.0};
  EnvPool pool(pc);
  pool.reset();
  auto object_q = [&](int i) { return Eigen::Quaterniond(pool.env(i).poses().object.rotation()); };
  for (int i = 0; i < 3; ++i) EXPECT_LT(so3::geodesic(pool.env(i).goal(), object_q(i)), 1e-6);
  GoalDistribution any;
  any.sampling = GoalSampling::kUniform;
  any.reset = ResetRotation::kUniform;
  pool.set_goals(any);
  EXPECT_EQ(pool.config().task.goal_sampling, GoalSampling::kUniform);
  EXPECT_EQ(pool.task().config().object_reset_rotation, ResetRotation::kUniform);
  EXPECT_EQ(pool.task().config().goal_sampling, GoalSampling::kUniform);
  pool.reset();
  double far = 0;
  for (int i = 0; i < 3; ++i)
    far = std::max(far, so3::geodesic(pool.env(i).goal(), object_q(i)));
  EXPECT_GT(far, 0.1);
  GoalDistribution bad;
  bad.sampling = GoalSampling::kRelative;
  bad.angle = {1.0, 0.0};
  EXPECT_THROW(pool.set_goals(bad), ConfigError);
}

TEST(ReorientEnv, ObservationSizesAndRanges) {
  EXPECT_EQ(proprio_layout().size(), 133);
  EXPECT_EQ(teacher_layout().size(), 154);
  EXPECT_EQ(critic_layout().size(), 190);
  EXPECT_THROW(obs_layout("nope"), std::invalid_argument);
  ReorientTask task{TaskConfig{}};
  EnvData env(task, 6);
  Rng rng(1);
  std::vector<float> a(20), obs(190);
  for (int s = 0; s < 200; ++s) {
    for (auto& x : a) x = float(rng.uniform(-1, 1));
    const StepInfo info = env.step_auto(task, a.data());
    const bool was_reset = info.terminated || info.truncated;  // actions restart at 0
    for (const ObsLayout* l : {&proprio_layout(), &teacher_layout(), &critic_layout()}) {
      env.observe(task, *l, obs.data(), false);
      for (int i = 0; i < l->size(); ++i) ASSERT_TRUE(std::isfinite(obs[i])) << l->name << i;
      const int jp = l->offset(ObsPart::kJointPos);
      for (int i = 0; i < 24; ++i) ASSERT_LE(std::abs(obs[jp + i]), 1.1f) << l->name;
      const int act = l->offset(ObsPart::kActions);
      for (int i = 0; i < 20; ++i) ASSERT_EQ(obs[act + i], was_reset ? 0.f : a[i]);
    }
    const int q = teacher_layout().offset(ObsPart::kObjectQuat);
    env.observe(task, teacher_layout(), obs.data(), false);
    EXPECT_GE(obs[q], 0.f);
    EXPECT_NEAR(Eigen::Vector4f(obs[q], obs[q + 1], obs[q + 2], obs[q + 3]).norm(), 1.f, 1e-4);
  }
}

// The reward's rotation distance before it used so3::geodesic: IsaacLab's
// 2 asin(min(|vec(q_obj q_goal^-1)|, 1)).
double isaaclab_rot_dist(const Eigen::Quaterniond& q_obj, const Eigen::Quaterniond& q_goal) {
  const Eigen::Quaterniond d = q_obj.normalized() * q_goal.normalized().conjugate();
  return 2.0 * std::asin(std::min(d.vec().norm(), 1.0));
}

TEST(ReorientEnv, RewardRotationDistanceIsTheGeodesicWithinRoundingOfIsaacLabsFormula) {
  Rng rng(3);
  double max_diff = 0, max_diff_small = 0;
  for (int i = 0; i < 200000; ++i) {
    const Eigen::Quaterniond a = so3::random_uniform(rng), b = so3::random_uniform(rng);
    const double g = so3::geodesic(a, b);
    // Not bit-identical (they round differently), and within 3.1 rad only: near pi the asin
    // form loses digits (|vec| -> 1; up to ~1e-9 off), the atan2 form does not.
    if (g <= 3.1) max_diff = std::max(max_diff, std::abs(g - isaaclab_rot_dist(a, b)));
    // Around the success tolerance (a goal at most 0.2 rad away).
    const Eigen::Quaterniond near = a * so3::from_axis_angle(so3::random_axis(rng),
                                                             0.2 * rng.uniform());
    max_diff_small =
        std::max(max_diff_small, std::abs(so3::geodesic(a, near) - isaaclab_rot_dist(a, near)));
  }
  EXPECT_LE(max_diff, 1e-12);
  EXPECT_LE(max_diff_small, 1e-15);

  const ReorientTask task(resting_config());
  const Eigen::Quaterniond a = so3::random_uniform(rng), b = so3::random_uniform(rng);
  EXPECT_EQ(task.reward(task.p_ref(), a, b, Eigen::VectorXf::Zero(20)).rot_dist,
            so3::geodesic(a, b));
}

TEST(ReorientEnv, RewardFormulaDoesNotChangeSuccessDecisionsOfARollout) {
  // Goals close to the spawn orientation and a wide tolerance, so that goals are reached and
  // re-sampled: the only way the rotation distance feeds back into the state.
  TaskConfig c;
  c.goal_sampling = GoalSampling::kRelative;
  c.goal_angle = {0.0, 0.6};
  c.success_tolerance = 0.4;
  ReorientTask task(c);
  EnvData env(task, 5);
  Rng rng(8);
  std::vector<float> a(20);
  int successes = 0;
  for (int s = 0; s < 300; ++s) {
    for (auto& x : a) x = float(rng.uniform(-1, 1));
    const Eigen::Quaterniond goal = env.goal();
    const StepInfo info = env.step_auto(task, a.data());
    if (info.terminated || info.truncated) continue;  // the world was reset
    const double old = isaaclab_rot_dist(env.world().object_rotation(), goal);
    ASSERT_NEAR(info.rot_dist, old, 1e-12) << "step " << s;
    ASSERT_EQ(info.success, old <= c.success_tolerance) << "step " << s;
    successes += info.success;
  }
  EXPECT_GT(successes, 0);
}

TEST(ReorientEnv, IdenticalSeedsGiveIdenticalResults) {
  ReorientTask task{TaskConfig{}};
  auto run = [&](std::uint64_t seed) {
    EnvData env(task, seed);
    Rng rng(9);
    std::vector<float> a(20), obs(190), all;
    for (int s = 0; s < 300; ++s) {
      for (auto& x : a) x = float(rng.uniform(-1, 1));
      const StepInfo i = env.step_auto(task, a.data());
      env.observe(task, critic_layout(), obs.data(), false);
      all.insert(all.end(), obs.begin(), obs.end());
      all.push_back(float(i.reward));
    }
    return all;
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_NE(run(7), run(8));
}

}  // namespace
}  // namespace reorient
