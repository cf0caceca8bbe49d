// Resampling with a validity mask, and observe(): what the policy sees.
#include "engine/render/observation.h"

#include <gtest/gtest.h>

#include <set>

#include "engine/assets/objects.h"
#include "tests/render/render_fixture.h"

namespace reorient::render {
namespace {

PointCloud line_cloud(std::size_t m) {
  PointCloud c;
  for (std::size_t i = 0; i < m; ++i) c.push_back({float(i), 0, 0}, {0.5f, 0.5f, 0.5f});
  return c;
}

TEST(Resample, NoVisiblePointsGiveAnAllInvalidMask) {
  Rng rng(1);
  const MaskedCloud m = resample_with_mask(PointCloud(), 64, 0.002, 0.005, true, rng);
  EXPECT_EQ(m.cloud.size(), 64u);
  EXPECT_EQ(m.visible, 0u);
  for (auto b : m.mask) EXPECT_EQ(b, 0);
  for (float x : m.cloud.values()) EXPECT_EQ(x, 0.f);
}

TEST(Resample, MoreThanNPointsGiveADistinctSubsetAllValid) {
  Rng rng(2);
  const MaskedCloud m = resample_with_mask(line_cloud(1000), 100, 0, 0, true, rng);
  ASSERT_EQ(m.cloud.size(), 100u);
  EXPECT_EQ(m.visible, 100u);
  std::set<float> xs;
  for (std::size_t i = 0; i < 100; ++i) {
    EXPECT_EQ(m.mask[i], 1);
    xs.insert(m.cloud.xyz(i).x());
  }
  EXPECT_EQ(xs.size(), 100u) << "subsampling must not repeat points";
}

TEST(Resample, FewerThanNPointsArePaddedAndMasked) {
  Rng rng(3);
  const MaskedCloud m = resample_with_mask(line_cloud(10), 32, 0, 0, true, rng);
  ASSERT_EQ(m.cloud.size(), 32u);
  EXPECT_EQ(m.visible, 10u);
  std::set<float> valid;
  bool shuffled = false;
  for (std::size_t i = 0; i < 10; ++i) {
    EXPECT_EQ(m.mask[i], 1);
    valid.insert(m.cloud.xyz(i).x());
    shuffled |= m.cloud.xyz(i).x() != float(i);
  }
  EXPECT_EQ(valid.size(), 10u) << "every visible point appears once among the valid rows";
  EXPECT_TRUE(shuffled);
  for (std::size_t i = 10; i < 32; ++i) {
    EXPECT_EQ(m.mask[i], 0);
    EXPECT_TRUE(valid.count(m.cloud.xyz(i).x())) << "padding repeats visible points";
  }
}

TEST(Resample, JitterIsClippedAndOnlyMovesPoints) {
  Rng rng(4);
  const MaskedCloud m = resample_with_mask(line_cloud(50), 50, 0.01, 0.004, false, rng);
  double moved = 0;
  for (std::size_t i = 0; i < 50; ++i) {
    const Eigen::Vector3f d =
        m.cloud.xyz(i) - Eigen::Vector3f(std::round(m.cloud.xyz(i).x()), 0, 0);
    EXPECT_LE(d.cwiseAbs().maxCoeff(), 0.004f + 1e-5f);  // float ulp at x ~ 50
    moved += d.norm();
  }
  EXPECT_GT(moved, 0.01);
}

TEST(Observe, GivesTheCurrentCloudMaskGoalAndCentroids) {
  REORIENT_RENDERER_OR_SKIP(r);
  const ObjectModel& obj = library_object("peach");
  const int id = r.add_mesh(obj.mesh);
  const std::vector<Camera> rig = make_rig(CameraRigConfig{});
  Rng rng(9);
  const Eigen::Vector3f pos(0.01f, 0, 0.5f);
  std::vector<SceneInstances> envs(2);
  envs[0] = {Instance{id, Eigen::Isometry3f(Eigen::Translation3f(pos)), kObject, 1.f, {}}};
  // env 1: the object far behind every camera: nothing visible.
  envs[1] = {Instance{id, Eigen::Isometry3f(Eigen::Translation3f(0, 0, -20)), kObject, 1.f, {}}};
  const so3::Quat goal = so3::from_axis_angle({0, 0, 1}, 1.0);
  std::vector<GoalSpec> goals(2, GoalSpec{&obj.mesh, goal, pos, 1.f});
  ObservationConfig cfg;
  cfg.num_points = 512;
  cfg.goal_points = 256;
  ObserveTimings t;
  const auto obs = observe(&r, rig, envs, goals, cfg, rng, &t);
  ASSERT_EQ(obs.size(), 2u);
  EXPECT_EQ(obs[0].current.cloud.size(), 512u);
  EXPECT_EQ(obs[0].current.visible, 512u) << "three views of a peach give more than 512 points";
  EXPECT_LT((obs[0].current_centroid - pos).norm(), 0.02f) << "a partial view's centroid is near";
  EXPECT_EQ(obs[0].goal.size(), 256u);
  EXPECT_LT((obs[0].goal_centroid - pos).norm(), 0.005f);
  EXPECT_EQ(obs[1].current.visible, 0u);
  EXPECT_EQ(obs[1].current_centroid, Eigen::Vector3f::Zero());
  EXPECT_GT(t.draw_s, 0);
  EXPECT_GT(t.readback_s, 0);
}

}  // namespace
}  // namespace reorient::render
