#include "engine/perception/pose_estimator.h"

#include <gtest/gtest.h>

#include "engine/assets/objects.h"
#include "engine/core/numbers.h"
#include "engine/core/rng.h"
#include "engine/geometry/so3.h"

namespace reorient::perception {
namespace {

/// What a camera sees of `object` at `pose`: surface samples, the far side removed, jittered,
/// in the world frame.
PointCloud partial_view(const Mesh& mesh, const Eigen::Isometry3d& pose, std::uint64_t seed,
                        double jitter = 0.001) {
  Rng rng(seed);
  PointCloud cloud = sample_surface(mesh, 3000, rng);
  rotate(&cloud, Eigen::Quaterniond(pose.linear()));
  // The camera looks from +x+z (world), as the rig's front cameras do.
  cloud = occlude_visible_side(cloud, 0.5, Eigen::Vector3d(1, 0.3, 0.6));
  translate(&cloud, pose.translation().cast<float>());
  if (jitter > 0) reorient::jitter(&cloud, float(jitter), float(3 * jitter), rng);
  return cloud;
}

Eigen::Isometry3d random_pose(Rng& rng) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = so3::random_uniform(rng).toRotationMatrix();
  t.translation() = Eigen::Vector3d(0.02, -0.39, 0.6) +
                    0.01 * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal());
  return t;
}

double translation_error(const PoseEstimate& e, const Eigen::Isometry3d& truth) {
  return (e.pose.translation() - truth.translation()).norm();
}

TEST(PoseEstimator, GlobalRegistrationRecoversAKnownPoseOfAPartialCloud) {
  // The cube needs its colours: geometrically it fits in 24 ways. The can is scored modulo its
  // axis (its label is finer than the voxel grid).
  for (const std::string name : {"rubiks_cube", "tuna_can"}) {
    const ObjectModel& obj = library_object(name);
    PoseEstimator est(obj.mesh, PoseEstimatorConfig{}, 7);
    Rng rng(11);
    int good = 0;
    for (int trial = 0; trial < 6; ++trial) {
      const Eigen::Isometry3d truth = random_pose(rng);
      const PoseEstimate e = est.global(partial_view(obj.mesh, truth, 100 + trial), trial);
      ASSERT_TRUE(e.ok) << name << " trial " << trial << ": " << e.failure;
      EXPECT_EQ(e.stage, EstimateStage::kRefined);
      const double rot = rotation_error(e.pose.linear(), truth.linear(),
                                        name == "tuna_can" ? Symmetry::kAxialZ : Symmetry::kNone);
      if (rot < 0.1 && translation_error(e, truth) < 0.005) ++good;
      EXPECT_GT(e.fitness, 0.0);
      EXPECT_GT(e.seconds, 0.0);
    }
    EXPECT_GE(good, 5) << name;
  }
}

TEST(PoseEstimator, GlobalRegistrationFailsCleanlyOnNoise) {
  const ObjectModel& obj = library_object("rubiks_cube");
  PoseEstimator est(obj.mesh, PoseEstimatorConfig{}, 7);
  Rng rng(3);
  PointCloud noise;
  for (int i = 0; i < 1500; ++i)
    noise.push_back(Eigen::Vector3f(rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05),
                                    rng.uniform(-0.05, 0.05)),
                    Eigen::Vector3f(rng.uniform(), rng.uniform(), rng.uniform()));
  const PoseEstimate e = est.global(noise);
  if (e.ok) {
    EXPECT_LT(e.fitness, 0.5);  // a hypothesis may pass the bar, but fits badly
  } else {
    EXPECT_EQ(e.stage, EstimateStage::kFailed);
    EXPECT_NE(e.failure.find("global registration"), std::string::npos) << e.failure;
  }
}

TEST(PoseEstimator, TrackingConvergesFromAPerturbedStart) {
  const ObjectModel& obj = library_object("rubiks_cube");
  PoseEstimator est(obj.mesh, PoseEstimatorConfig{}, 7);
  Rng rng(5);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Isometry3d truth = random_pose(rng);
    Eigen::Isometry3d start = truth;
    start.linear() = so3::random_at_angle(0.15, rng).toRotationMatrix() * truth.linear();
    start.translation() += Eigen::Vector3d(0.004, -0.003, 0.002);
    const PoseEstimate e = est.refine(partial_view(obj.mesh, truth, 200 + trial), start);
    ASSERT_TRUE(e.ok) << e.failure;
    EXPECT_EQ(e.stage, EstimateStage::kTracked);
    EXPECT_LT(rotation_error(e.pose.linear(), truth.linear()), 0.05) << trial;
    EXPECT_LT(translation_error(e, truth), 0.003) << trial;
    EXPECT_GT(e.fitness, 0.8);
  }
}

TEST(PoseEstimator, TrackerFollowsAMovingObjectAndKeepsItsEstimateWhenOccluded) {
  const ObjectModel& obj = library_object("rubiks_cube");
  PoseEstimator est(obj.mesh, PoseEstimatorConfig{}, 7);
  PoseTracker tracker(est);
  Rng rng(9);
  Eigen::Isometry3d truth = random_pose(rng);
  const Eigen::Quaterniond step = so3::from_axis_angle(Eigen::Vector3d(0.3, 1, 0.2), 0.05);
  for (int t = 0; t < 8; ++t) {
    truth.linear() = step.toRotationMatrix() * truth.linear();
    truth.translation() += Eigen::Vector3d(0.001, 0, -0.0005);
    const PoseEstimate e = tracker.update(partial_view(obj.mesh, truth, 300 + t));
    ASSERT_TRUE(e.ok) << t << ": " << e.failure;
    EXPECT_EQ(e.stage, t == 0 ? EstimateStage::kRefined : EstimateStage::kTracked) << t;
    EXPECT_LT(rotation_error(e.pose.linear(), truth.linear()), 0.1) << t;
  }
  EXPECT_EQ(tracker.global_calls(), 1);
  const Eigen::Isometry3d kept = tracker.last().pose;
  // Fully occluded, then a handful of points: a failure that keeps the last estimate.
  for (const PointCloud& cloud : {PointCloud(), PointCloud(4)}) {
    const PoseEstimate e = tracker.update(cloud);
    EXPECT_FALSE(e.ok);
    EXPECT_NE(e.failure.find("observed points"), std::string::npos) << e.failure;
    ASSERT_TRUE(tracker.has_last());
    EXPECT_TRUE(tracker.last().pose.isApprox(kept));
  }
  // The estimator alone fails the same way.
  EXPECT_FALSE(est.global(PointCloud()).ok);
  EXPECT_FALSE(est.refine(PointCloud(4), kept).ok);
  tracker.reset();
  EXPECT_FALSE(tracker.has_last());
}

TEST(PoseEstimator, RotationErrorModuloSymmetry) {
  Rng rng(1);
  const Eigen::Matrix3d r = so3::random_uniform(rng).toRotationMatrix();
  // A quarter turn about a cube axis, and any turn about the can's axis (and its flip).
  const Eigen::Matrix3d quarter = so3::from_axis_angle({0, 1, 0}, kPi / 2).toRotationMatrix();
  EXPECT_NEAR(rotation_error(r * quarter, r), kPi / 2, 1e-9);
  EXPECT_NEAR(rotation_error(r * quarter, r, Symmetry::kCube), 0.0, 1e-6);
  const Eigen::Matrix3d spin = so3::from_axis_angle({0, 0, 1}, 2.0).toRotationMatrix();
  const Eigen::Matrix3d flip = so3::from_axis_angle({1, 0, 0}, kPi).toRotationMatrix();
  EXPECT_NEAR(rotation_error(r * spin, r, Symmetry::kAxialZ), 0.0, 1e-6);
  EXPECT_NEAR(rotation_error(r * flip, r, Symmetry::kAxialZ), 0.0, 1e-6);
  const Eigen::Matrix3d tilt = so3::from_axis_angle({1, 0, 0}, 0.3).toRotationMatrix();
  EXPECT_NEAR(rotation_error(r * tilt, r, Symmetry::kAxialZ), 0.3, 1e-6);
  EXPECT_NEAR(rotation_error(r * tilt, r, Symmetry::kCube), 0.3, 1e-6);
  EXPECT_EQ(symmetry_of("tuna_can"), Symmetry::kAxialZ);
  EXPECT_EQ(symmetry_of("pear"), Symmetry::kNone);
}

TEST(PoseEstimator, RefusesAnEmptyMesh) {
  EXPECT_THROW(PoseEstimator(Mesh{}, PoseEstimatorConfig{}), std::invalid_argument);
}

}  // namespace
}  // namespace reorient::perception
