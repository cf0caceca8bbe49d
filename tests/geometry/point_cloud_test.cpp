#include "engine/geometry/point_cloud.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <vector>

namespace reorient {
namespace {

// n points on the unit sphere; each point's red channel holds its index (a unique id).
PointCloud sphere(std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.push_back(so3::random_axis(rng).cast<float>(), Eigen::Vector3f(float(i), 0.5f, 0.25f));
  }
  return c;
}

std::vector<int> ids(const PointCloud& c) {
  std::vector<int> out;
  for (std::size_t i = 0; i < c.size(); ++i) out.push_back(static_cast<int>(c.rgb(i).x()));
  return out;
}

TEST(PointCloud, LayoutIsRowMajorXyzRgb) {
  PointCloud c;
  c.push_back({1, 2, 3}, {0.1f, 0.2f, 0.3f});
  c.push_back({4, 5, 6}, {0.4f, 0.5f, 0.6f});
  ASSERT_EQ(c.size(), 2u);
  const std::vector<float> expected = {1, 2, 3, 0.1f, 0.2f, 0.3f, 4, 5, 6, 0.4f, 0.5f, 0.6f};
  EXPECT_EQ(c.values(), expected);
  EXPECT_EQ(c.matrix()(1, 4), 0.5f);
}

TEST(PointCloud, Centroid) {
  PointCloud c;
  c.push_back({0, 0, 0}, {0, 0, 0});
  c.push_back({2, 0, 0}, {0, 0, 0});
  c.push_back({1, 3, -3}, {0, 0, 0});
  EXPECT_LT((centroid(c) - Eigen::Vector3f(1, 1, -1)).norm(), 1e-6f);
  EXPECT_THROW(centroid(PointCloud()), std::invalid_argument);
}

TEST(PointCloud, NormaliseUnitSphereAndUndo) {
  PointCloud c = sphere(500, 1);
  for (std::size_t i = 0; i < c.size(); ++i) c.xyz(i) = c.xyz(i) * 3.f + Eigen::Vector3f(1, 2, 3);
  c.xyz(7) *= 2.f;  // one far point
  const PointCloud original = c;
  const Eigen::Vector3f before = centroid(c);
  const Normalisation n = normalise_unit_sphere(&c);
  EXPECT_LT((n.centroid - before).norm(), 1e-5f);
  EXPECT_LT(centroid(c).norm(), 1e-5f);
  float max_norm = 0.f;
  for (std::size_t i = 0; i < c.size(); ++i) max_norm = std::max(max_norm, c.xyz(i).norm());
  EXPECT_NEAR(max_norm, 1.f, 1e-6f);
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3f back = c.xyz(i) / n.scale + n.centroid;
    EXPECT_LT((back - original.xyz(i)).norm(), 1e-5f);
    EXPECT_EQ(c.rgb(i), original.rgb(i));
  }
  PointCloud single;
  single.push_back({5, 5, 5}, {1, 1, 1});
  single.push_back({5, 5, 5}, {1, 1, 1});
  EXPECT_EQ(normalise_unit_sphere(&single).scale, 1.f);
  EXPECT_EQ(single.xyz(1), Eigen::Vector3f::Zero());
}

TEST(PointCloud, RotateAndTranslate) {
  PointCloud c;
  c.push_back({1, 0, 0}, {0.2f, 0.3f, 0.4f});
  rotate(&c, so3::from_axis_angle(Eigen::Vector3d::UnitZ(), M_PI / 2));
  EXPECT_LT((c.xyz(0) - Eigen::Vector3f(0, 1, 0)).norm(), 1e-7f);
  translate(&c, {1, 1, 1});
  EXPECT_LT((c.xyz(0) - Eigen::Vector3f(1, 2, 1)).norm(), 1e-7f);
  EXPECT_EQ(c.rgb(0), Eigen::Vector3f(0.2f, 0.3f, 0.4f));
}

TEST(PointCloud, ResampleToExactlyN) {
  const PointCloud c = sphere(100, 2);
  Rng rng(3);
  const PointCloud down = resample(c, 30, rng);
  ASSERT_EQ(down.size(), 30u);
  std::vector<int> d = ids(down);
  EXPECT_EQ(std::set<int>(d.begin(), d.end()).size(), 30u);  // without replacement
  for (std::size_t i = 0; i < down.size(); ++i) {
    EXPECT_EQ(down.xyz(i), c.xyz(static_cast<std::size_t>(d[i])));
  }
  const PointCloud up = resample(c, 257, rng);
  ASSERT_EQ(up.size(), 257u);
  std::vector<int> u = ids(up);
  EXPECT_EQ(std::set<int>(u.begin(), u.end()).size(), 100u);  // every point at least once
  for (std::size_t i = 0; i < up.size(); ++i) {
    EXPECT_EQ(up.xyz(i), c.xyz(static_cast<std::size_t>(u[i])));
  }
  EXPECT_EQ(resample(c, 100, rng).size(), 100u);
  EXPECT_EQ(resample(c, 0, rng).size(), 0u);
  EXPECT_THROW(resample(PointCloud(), 10, rng), std::invalid_argument);
}

TEST(PointCloud, JitterRespectsClip) {
  const PointCloud c = sphere(2000, 4);
  PointCloud j = c;
  Rng rng(5);
  jitter(&j, 0.05f, 0.02f, rng);
  float max_delta = 0.f;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3f delta = j.xyz(i) - c.xyz(i);
    max_delta = std::max(max_delta, delta.cwiseAbs().maxCoeff());
    EXPECT_EQ(j.rgb(i), c.rgb(i));
  }
  EXPECT_LE(max_delta, 0.02f + 1e-6f);
  EXPECT_GT(max_delta, 0.019f);  // the clip is reached (sigma is larger than it)

  PointCloud free = c;
  jitter(&free, 0.01f, 0.f, rng);
  double sum_sq = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) sum_sq += (free.xyz(i) - c.xyz(i)).squaredNorm();
  EXPECT_NEAR(std::sqrt(sum_sq / (3.0 * c.size())), 0.01, 0.001);
  EXPECT_THROW(jitter(&free, -1.f, 0.f, rng), std::invalid_argument);
}

TEST(PointCloud, ShuffleIsAPermutation) {
  const PointCloud c = sphere(300, 6);
  PointCloud s = c;
  Rng rng(7);
  shuffle(&s, rng);
  std::vector<int> order = ids(s);
  EXPECT_NE(order, ids(c));
  for (std::size_t i = 0; i < s.size(); ++i) {
    EXPECT_EQ(s.xyz(i), c.xyz(static_cast<std::size_t>(order[i])));
  }
  std::sort(order.begin(), order.end());
  EXPECT_EQ(order, ids(c));
}

TEST(PointCloud, OccludeRemovesTheTargetFraction) {
  const PointCloud c = sphere(1000, 8);
  for (OcclusionMode mode : {OcclusionMode::kPlane, OcclusionMode::kVisibleSide}) {
    Rng rng(9);
    for (double f : {0.0, 0.1, 0.3, 0.5, 0.75, 0.9}) {
      const PointCloud o = occlude(c, f, mode, rng);
      EXPECT_EQ(o.size(), 1000u - static_cast<std::size_t>(std::lround(f * 1000))) << f;
      const std::vector<int> kept = ids(o);
      EXPECT_TRUE(std::is_sorted(kept.begin(), kept.end()));  // order kept, no duplicates
      EXPECT_EQ(std::set<int>(kept.begin(), kept.end()).size(), kept.size());
    }
    const PointCloud tiny = sphere(10, 10);
    EXPECT_EQ(occlude(tiny, 0.999, mode, rng).size(), 1u);
    EXPECT_EQ(occlude(tiny, 0.99, mode, rng).size(), 1u);
    EXPECT_THROW(occlude(c, 1.0, mode, rng), std::invalid_argument);
    EXPECT_THROW(occlude(c, -0.1, mode, rng), std::invalid_argument);
    EXPECT_THROW(occlude(PointCloud(), 0.5, mode, rng), std::invalid_argument);
  }
}

TEST(PointCloud, PlaneOcclusionIsAQuantileCut) {
  // Points on a line: whatever the direction, a plane cut keeps a prefix or a suffix.
  PointCloud line;
  for (int i = 0; i < 100; ++i) line.push_back({float(i), 0, 0}, {float(i), 0, 0});
  Rng rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const std::vector<int> kept = ids(occlude(line, 0.3, OcclusionMode::kPlane, rng));
    ASSERT_EQ(kept.size(), 70u);
    const bool prefix = kept.front() == 0 && kept.back() == 69;
    const bool suffix = kept.front() == 30 && kept.back() == 99;
    EXPECT_TRUE(prefix || suffix) << kept.front() << ".." << kept.back();
  }
}

TEST(PointCloud, VisibleSideKeepsOneHemisphereOfASphere) {
  const PointCloud c = sphere(2000, 12);
  Rng rng(13);
  for (int trial = 0; trial < 10; ++trial) {
    const PointCloud o = occlude(c, 0.5, OcclusionMode::kVisibleSide, rng);
    ASSERT_EQ(o.size(), 1000u);
    // A hemispherical shell has its centroid at half the radius, towards the camera.
    const Eigen::Vector3f m = centroid(o);
    EXPECT_GT(m.norm(), 0.4f);
    const Eigen::Vector3f dir = m.normalized();
    int front = 0;
    for (std::size_t i = 0; i < o.size(); ++i) front += o.xyz(i).dot(dir) > -0.1f ? 1 : 0;
    EXPECT_GT(front, 950);
  }
}

// A small sheet (z = 1, x in [0, 0.5]) over a large one (z = 0, x in [0, 1]), ids: top first.
PointCloud two_sheets() {
  Rng gen(14);
  PointCloud c;
  for (int i = 0; i < 1000; ++i) {
    c.push_back({float(0.5 * gen.uniform()), float(gen.uniform()), 1.f}, {float(c.size()), 0, 0});
  }
  for (int i = 0; i < 2000; ++i) {
    c.push_back({float(gen.uniform()), float(gen.uniform()), 0.f}, {float(c.size()), 0, 0});
  }
  return c;
}

TEST(PointCloud, VisibleSideHidesWhatIsBehindAnotherSurface) {
  const PointCloud c = two_sheets();
  // Camera above (+z): about 1000 bottom points are hidden under the top sheet. A 25% cut must
  // take only those, whereas a cut by depth alone could take any of the 2000 bottom points.
  const PointCloud o = occlude_visible_side(c, 0.25, Eigen::Vector3d(0, 0, 2));
  ASSERT_EQ(o.size(), 2250u);
  std::vector<bool> kept(c.size(), false);
  for (int id : ids(o)) kept[id] = true;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (i < 1000) {
      EXPECT_TRUE(kept[i]) << "a top point was hidden: " << i;
    } else if (c.xyz(i).x() > 0.6f) {
      EXPECT_TRUE(kept[i]) << "a visible bottom point was hidden, x = " << c.xyz(i).x();
    }
  }
  // Camera below (-z): now the top sheet is behind the bottom one and is what goes.
  const PointCloud below = occlude_visible_side(c, 0.25, Eigen::Vector3d(0, 0, -1));
  std::size_t top_kept = 0;
  for (int id : ids(below)) top_kept += id < 1000 ? 1 : 0;
  EXPECT_EQ(top_kept, 250u);
}

TEST(PointCloud, VisibleSideFallsBackToTheFarthestPoints) {
  const PointCloud c = two_sheets();
  // 50% is more than is hidden (~1000): the rest are the farthest from the camera, i.e. more
  // bottom points; the top sheet survives whole.
  const PointCloud o = occlude_visible_side(c, 0.5, Eigen::Vector3d(0, 0, 1));
  ASSERT_EQ(o.size(), 1500u);
  std::size_t top_kept = 0;
  for (int id : ids(o)) top_kept += id < 1000 ? 1 : 0;
  EXPECT_EQ(top_kept, 1000u);
  EXPECT_THROW(occlude_visible_side(c, 0.5, Eigen::Vector3d::Zero()), std::invalid_argument);
  EXPECT_EQ(occlude_visible_side(c, 0.0, Eigen::Vector3d(1, 0, 0)).values(), c.values());
}

TEST(PointCloud, DeterministicForASeed) {
  const PointCloud c = sphere(500, 16);
  for (OcclusionMode mode : {OcclusionMode::kPlane, OcclusionMode::kVisibleSide}) {
    Rng a(17), b(17);
    EXPECT_EQ(occlude(c, 0.4, mode, a).values(), occlude(c, 0.4, mode, b).values());
  }
  Rng a(18), b(18);
  EXPECT_EQ(resample(c, 700, a).values(), resample(c, 700, b).values());
  PointCloud ja = c, jb = c;
  jitter(&ja, 0.01f, 0.02f, a);
  jitter(&jb, 0.01f, 0.02f, b);
  EXPECT_EQ(ja.values(), jb.values());
  shuffle(&ja, a);
  shuffle(&jb, b);
  EXPECT_EQ(ja.values(), jb.values());
  Rng c1(19);
  EXPECT_NE(occlude(c, 0.4, OcclusionMode::kPlane, c1).values(),
            occlude(c, 0.4, OcclusionMode::kPlane, c1).values());
}

}  // namespace
}  // namespace reorient
