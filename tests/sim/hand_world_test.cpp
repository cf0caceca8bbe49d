#include "engine/sim/hand_world.h"

#include <gtest/gtest.h>

#include "engine/core/rng.h"
#include "engine/sim/reorient_env.h"

namespace reorient {
namespace {

TEST(ShadowHand, ModelHasThePublishedStructure) {
  const HandModel& m = shadow_hand();
  EXPECT_EQ(m.num_joints(), 24);
  EXPECT_EQ(m.num_actuated(), 20);
  ASSERT_EQ(m.coupled.size(), 4u);
  for (const auto& [d, mid] : m.coupled) {
    EXPECT_EQ(m.links[d].parent, mid);
    EXPECT_EQ(m.links[d].joint.back(), '1');
    EXPECT_EQ(m.links[mid].joint.back(), '2');
  }
  EXPECT_EQ(m.fingertips.size(), 5u);
  EXPECT_NEAR(m.links[m.joint_index("FFJ2")].pos.z(), 0.045, 1e-12);  // proximal length
  EXPECT_NEAR(m.links[m.joint_index("THJ1")].pos.z(), 0.032, 1e-12);  // thumb middle length
  EXPECT_NEAR(m.links[m.joint_index("WRJ1")].upper, 0.488692, 1e-9);
  EXPECT_NEAR(m.links[m.joint_index("LFJ5")].upper, 0.785398, 1e-9);
  for (const auto& l : m.links) {
    EXPECT_LT(l.lower, l.upper) << l.joint;
    EXPECT_GT(l.mass, 0) << l.name;
    EXPECT_FALSE(l.shapes.empty()) << l.name;
    EXPECT_GT(l.effort, 0) << l.joint;
  }
  EXPECT_NEAR(m.total_mass(), 0.1 + 0.3 + 4 * (0.008 + 0.03 + 0.017 + 0.013) + 0.03 + 0.01 +
                                  0.04 + 0.005 + 0.02 + 0.017, 1e-9);
  EXPECT_THROW(m.joint_index("XXJ9"), std::invalid_argument);
}

class HandWorldTest : public ::testing::Test {
 protected:
  HandWorldTest() : task_(TaskConfig{}) {}
  HandWorld make_world() {
    PhysicsParams p;
    return HandWorld(task_.hand(), task_.hand_base(), task_.object_shape(), p);
  }
  ReorientTask task_;
};

TEST_F(HandWorldTest, LinkPosesMatchForwardKinematics) {
  HandWorld w = make_world();
  Rng rng(3);
  const HandModel& m = task_.hand();
  Eigen::VectorXd q(24);
  for (int j = 0; j < 24; ++j) q[j] = rng.uniform(m.links[j].lower, m.links[j].upper);
  w.set_state(q, Eigen::VectorXd::Zero(24), {0, 0, 2}, Eigen::Quaterniond::Identity(),
              Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  std::vector<Eigen::Isometry3d> fk, bt;
  hand_forward_kinematics(m, task_.hand_base(), q, &fk);
  w.link_poses(&bt);
  for (int i = 0; i < 24; ++i) {
    EXPECT_LT((fk[i].translation() - bt[i].translation()).norm(), 1e-5) << m.links[i].name;
    EXPECT_LT((fk[i].rotation() - bt[i].rotation()).norm(), 1e-5) << m.links[i].name;
  }
  // Palm up: the palm normal (-y of the palm) points to +z in the world.
  EXPECT_GT((bt[m.palm].rotation() * -Eigen::Vector3d::UnitY()).z(), 0.99);
}

TEST_F(HandWorldTest, EveryActuatedJointReachesItsTargetIn500ms) {
  // One joint at a time from the neutral pose (all zero) to a target 15 % inside either limit;
  // the others hold 0, so fingers do not run into each other.
  HandWorld w = make_world();
  w.set_object_enabled(false);
  const HandModel& m = task_.hand();
  for (int j : m.actuated) {
    const HandLink& l = m.links[j];
    for (double frac : {0.15, 0.85}) {
      w.set_state(Eigen::VectorXd::Zero(24), Eigen::VectorXd::Zero(24), {0, 0, 2},
                  Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(),
                  Eigen::Vector3d::Zero());
      Eigen::VectorXd target = Eigen::VectorXd::Zero(24);
      target[j] = l.lower + frac * (l.upper - l.lower);
      for (const auto& [d, mid] : m.coupled) target[d] = target[mid];
      w.set_targets(target);
      double max_coupling_gap = 0;
      for (int s = 0; s < 60; ++s) {
        w.step();
        const Eigen::VectorXd q = w.joint_positions();
        if (s < 5) continue;  // the solver's first-step transient (20 iterations)
        for (const auto& [d, mid] : m.coupled)
          max_coupling_gap = std::max(max_coupling_gap, std::abs(q[d] - q[mid]));
      }
      const Eigen::VectorXd q = w.joint_positions();
      EXPECT_NEAR(q[j], target[j], 0.05) << l.joint << " to " << target[j];
      EXPECT_LT(max_coupling_gap, 0.03) << l.joint;
      for (int k = 0; k < 24; ++k)
        EXPECT_NEAR(q[k], target[k], 0.05) << m.links[k].joint << " while driving " << l.joint;
    }
  }
}

TEST_F(HandWorldTest, LinkVelocitiesMatchFiniteDifferences) {
  HandWorld w = make_world();
  w.set_object_enabled(false);
  Eigen::VectorXd target = Eigen::VectorXd::Zero(24);
  const HandModel& m = task_.hand();
  for (int j = 0; j < 24; ++j) target[j] = 0.6 * m.links[j].upper + 0.4 * m.links[j].lower;
  w.set_targets(target);
  for (int s = 0; s < 3; ++s) w.step();
  std::vector<Eigen::Isometry3d> a, b;
  std::vector<Eigen::Vector3d> lin0, ang0, lin1, ang1;
  w.link_poses(&a);
  w.link_velocities(&lin0, &ang0);
  w.step();
  w.link_poses(&b);
  w.link_velocities(&lin1, &ang1);
  const double dt = 1.0 / 120.0;
  for (int l : m.fingertips) {
    const Eigen::Vector3d fd = (b[l].translation() - a[l].translation()) / dt;
    const Eigen::Vector3d mean = 0.5 * (lin0[l] + lin1[l]);
    EXPECT_LT((fd - lin1[l]).norm(), 0.05 + 0.1 * fd.norm()) << m.links[l].name << " fd "
        << fd.transpose() << " bullet " << lin1[l].transpose() << " mean " << mean.transpose();
  }
}

TEST(ObjectShape, PrimitivesWhereExactHullsElsewhere) {
  EXPECT_EQ(object_shape_for(library_object("rubiks_cube")).type, ObjectShape::Type::kBox);
  EXPECT_EQ(object_shape_for(library_object("tuna_can")).type, ObjectShape::Type::kCylinder);
  const ObjectShape peach = object_shape_for(library_object("peach"));
  EXPECT_EQ(peach.type, ObjectShape::Type::kHull);
  EXPECT_GE(peach.hull.size(), 12u);
  EXPECT_LE(peach.hull.size(), 64u);
}

}  // namespace
}  // namespace reorient
