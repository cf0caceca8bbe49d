#include "engine/geometry/so3.h"

#include <gtest/gtest.h>

#include "engine/core/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace reorient::so3 {
namespace {

constexpr double kPi = 3.14159265358979323846;

Quat identity() { return Quat::Identity(); }

// Kolmogorov-Smirnov statistic of `samples` against the uniform-rotation angle CDF
// F(theta) = (theta - sin theta) / pi.
double ks_statistic(std::vector<double> samples) {
  return stats::ks_statistic(std::move(samples),
                             [](double t) { return (t - std::sin(t)) / kPi; });
}

TEST(So3, WxyzOrderAndNormalisation) {
  const Quat q = from_wxyz({1, 2, 3, 4});
  const double n = std::sqrt(30.0);
  const auto w = to_wxyz(q);
  EXPECT_NEAR(w[0], 1 / n, 1e-15);
  EXPECT_NEAR(w[1], 2 / n, 1e-15);
  EXPECT_NEAR(w[2], 3 / n, 1e-15);
  EXPECT_NEAR(w[3], 4 / n, 1e-15);
  EXPECT_NEAR(q.w(), 1 / n, 1e-15);  // Eigen's w() is the scalar
}

TEST(So3, FromWxyzRejectsZeroAndNonFinite) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(from_wxyz({0, 0, 0, 0}), std::invalid_argument);
  EXPECT_THROW(from_wxyz({nan, 0, 0, 1}), std::invalid_argument);
  EXPECT_THROW(from_wxyz({1, inf, 0, 0}), std::invalid_argument);
  EXPECT_NO_THROW(from_wxyz({0, 0, 0, 1e-200}));
}

TEST(So3, CanonicalHasNonNegativeW) {
  const Quat q = from_wxyz({-0.5, 0.5, -0.5, 0.5});
  const Quat c = canonical(q);
  EXPECT_GE(c.w(), 0.0);
  EXPECT_DOUBLE_EQ(c.x(), -0.5);
  EXPECT_NEAR(geodesic(q, c), 0.0, 1e-15);
}

TEST(So3, GeodesicSymmetricBoundedAndSignInvariant) {
  Rng rng(1);
  for (int i = 0; i < 1000; ++i) {
    const Quat a = random_uniform(rng);
    const Quat b = random_uniform(rng);
    const double d = geodesic(a, b);
    EXPECT_GE(d, 0.0);
    EXPECT_LE(d, kPi);
    EXPECT_NEAR(d, geodesic(b, a), 1e-12);
    const Quat neg_b(-b.w(), -b.x(), -b.y(), -b.z());
    EXPECT_NEAR(d, geodesic(a, neg_b), 1e-12);
    EXPECT_NEAR(geodesic(a, Quat(-a.w(), -a.x(), -a.y(), -a.z())), 0.0, 1e-15);
    // Agrees with the textbook 2 acos|<a,b>| away from the ill-conditioned ends.
    const double dot = std::min(1.0, std::abs(a.coeffs().dot(b.coeffs())));
    if (d > 0.1 && d < kPi - 0.1) {
      EXPECT_NEAR(d, 2.0 * std::acos(dot), 1e-9);
    }
  }
}

TEST(So3, GeodesicTriangleInequality) {
  Rng rng(2);
  int violations = 0;
  for (int i = 0; i < 2000; ++i) {
    const Quat a = random_uniform(rng);
    const Quat b = random_uniform(rng);
    const Quat c = random_uniform(rng);
    if (geodesic(a, c) > geodesic(a, b) + geodesic(b, c) + 1e-12) ++violations;
  }
  EXPECT_EQ(violations, 0);
}

TEST(So3, GeodesicExactNearZeroAndPi) {
  const Eigen::Vector3d axis(1, 2, -2);  // norm 3
  // From the identity: the relative quaternion is the rotation itself.
  for (double t : {1e-6, 1e-9, 1e-12}) {
    EXPECT_NEAR(geodesic(identity(), from_axis_angle(axis, t)), t, t * 1e-12) << t;
    EXPECT_NEAR(angle(from_axis_angle(axis, t)), t, t * 1e-12) << t;
  }
  for (double e : {1e-6, 1e-9}) {
    EXPECT_NEAR(geodesic(identity(), from_axis_angle(axis, kPi - e)), kPi - e, 1e-14) << e;
  }
  EXPECT_NEAR(geodesic(identity(), from_axis_angle(axis, kPi)), kPi, 1e-15);
  // Between two general rotations the product rounds at ~1e-16, so a 1e-6 rad offset is
  // measured to ~1e-10 relative (2 acos|<q1,q2>| would be off by ~1e-2 relative here).
  Rng rng(3);
  for (int i = 0; i < 100; ++i) {
    const Quat q = random_uniform(rng);
    const Eigen::Vector3d ax = random_axis(rng);
    EXPECT_NEAR(geodesic(q, q * from_axis_angle(ax, 1e-6)), 1e-6, 1e-6 * 1e-8);
    EXPECT_NEAR(geodesic(q, q * from_axis_angle(ax, kPi)), kPi, 1e-12);
    EXPECT_NEAR(geodesic(q, q * from_axis_angle(ax, kPi - 1e-6)), kPi - 1e-6, 1e-12);
  }
}

TEST(So3, RandomAtAngleHitsItsAngle) {
  Rng rng(4);
  for (double theta : {0.0, 1e-12, 1e-6, 0.01, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, kPi - 1e-7, kPi}) {
    for (int i = 0; i < 50; ++i) {
      const Quat q = random_at_angle(theta, rng);
      EXPECT_NEAR(q.norm(), 1.0, 1e-15);
      EXPECT_NEAR(geodesic(identity(), q), theta, 1e-14 + 1e-12 * theta) << theta;
    }
  }
  EXPECT_THROW(random_at_angle(-0.1, rng), std::invalid_argument);
  EXPECT_THROW(random_at_angle(3.2, rng), std::invalid_argument);
  EXPECT_THROW(random_at_angle(std::nan(""), rng), std::invalid_argument);
}

TEST(So3, RandomAxisIsUnitAndCentred) {
  Rng rng(5);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d a = random_axis(rng);
    ASSERT_NEAR(a.norm(), 1.0, 1e-12);
    mean += a / n;
  }
  // Each component has variance 1/3: the mean's standard error is 0.0041.
  EXPECT_LT(mean.cwiseAbs().maxCoeff(), 0.02);
}

TEST(So3, UniformSampleAnglesFollowHaarDensity) {
  const int n = 20000;
  const double critical_1pct = 1.628 / std::sqrt(static_cast<double>(n));
  Rng rng(6);
  std::vector<double> angles;
  std::vector<double> naive;  // uniform in angle: a wrong sampler the test must reject
  for (int i = 0; i < n; ++i) {
    const Quat q = random_uniform(rng);
    ASSERT_NEAR(q.norm(), 1.0, 1e-14);
    angles.push_back(angle(q));
    naive.push_back(angle(random_at_angle(rng.uniform(0.0, kPi), rng)));
  }
  EXPECT_LT(ks_statistic(angles), critical_1pct);
  EXPECT_GT(ks_statistic(naive), critical_1pct);
  // The rotated x axis of a Haar rotation is uniform on the sphere: mean ~ 0.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Rng rng2(7);
  for (int i = 0; i < n; ++i) mean += random_uniform(rng2) * Eigen::Vector3d::UnitX() / n;
  EXPECT_LT(mean.cwiseAbs().maxCoeff(), 0.02);
}

TEST(So3, AxisAngleRoundTrip) {
  Rng rng(8);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d axis = random_axis(rng);
    const double theta = rng.uniform(1e-6, kPi - 1e-6);
    const Quat q = from_axis_angle(3.0 * axis, theta);
    Eigen::Vector3d axis2;
    double theta2 = 0.0;
    to_axis_angle(q, &axis2, &theta2);
    EXPECT_NEAR(theta2, theta, 1e-12);
    EXPECT_LT((axis2 - axis).norm(), 1e-9);
    // The negated quaternion is the same axis and angle.
    to_axis_angle(Quat(-q.w(), -q.x(), -q.y(), -q.z()), &axis2, &theta2);
    EXPECT_NEAR(theta2, theta, 1e-12);
    EXPECT_LT((axis2 - axis).norm(), 1e-9);
  }
  Eigen::Vector3d axis;
  double theta = -1.0;
  to_axis_angle(identity(), &axis, &theta);
  EXPECT_EQ(theta, 0.0);
  EXPECT_EQ(axis, Eigen::Vector3d::UnitX());
  EXPECT_THROW(from_axis_angle(Eigen::Vector3d::Zero(), 1.0), std::invalid_argument);
}

TEST(So3, LogExpRoundTrip) {
  Rng rng(9);
  for (int i = 0; i < 500; ++i) {
    const Quat q = random_uniform(rng);
    EXPECT_LT(geodesic(exp(log(q)), q), 1e-12);
    const Eigen::Vector3d v = random_axis(rng) * rng.uniform(0.0, kPi - 1e-6);
    EXPECT_LT((log(exp(v)) - v).norm(), 1e-12);
  }
  for (double s : {1e-3, 1e-5, 1e-9, 1e-14}) {
    const Eigen::Vector3d v = Eigen::Vector3d(0.3, -0.4, 1.2).normalized() * s;
    EXPECT_LT((log(exp(v)) - v).norm(), s * 1e-12) << s;
    EXPECT_NEAR(angle(exp(v)), s, s * 1e-12) << s;
  }
  EXPECT_EQ(log(identity()), Eigen::Vector3d::Zero());
  EXPECT_LT(geodesic(exp(Eigen::Vector3d::Zero()), identity()), 1e-15);
}

TEST(So3, SlerpEndpointsMidpointAndShortestArc) {
  Rng rng(10);
  for (int i = 0; i < 200; ++i) {
    const Quat a = random_uniform(rng);
    const Quat b = random_uniform(rng);
    const double d = geodesic(a, b);
    EXPECT_LT(geodesic(slerp(a, b, 0.0), a), 1e-15);
    EXPECT_LT(geodesic(slerp(a, b, 1.0), b), 1e-15);
    const Quat mid = slerp(a, b, 0.5);
    EXPECT_NEAR(mid.norm(), 1.0, 1e-14);
    EXPECT_NEAR(geodesic(a, mid), d / 2, 1e-10);
    EXPECT_NEAR(geodesic(mid, b), d / 2, 1e-10);
    EXPECT_NEAR(geodesic(a, slerp(a, b, 0.25)), d / 4, 1e-10);
    // -b is the same rotation: the path does not change.
    EXPECT_LT(geodesic(slerp(a, Quat(-b.w(), -b.x(), -b.y(), -b.z()), 0.3), slerp(a, b, 0.3)),
              1e-10);
  }
}

TEST(So3, CompositionAppliesRightFactorFirst) {
  const double h = std::sqrt(0.5);
  const Quat qa = from_wxyz({h, 0, 0, h});  // +90 deg about z
  const Quat qb = from_wxyz({h, h, 0, 0});  // +90 deg about x
  const Eigen::Vector3d p(0, 1, 0);
  // b first: y -> z about x, then z is fixed by the z rotation.
  EXPECT_LT((qa * qb * p - Eigen::Vector3d(0, 0, 1)).norm(), 1e-15);
  // a first: y -> -x about z, then -x is fixed by the x rotation.
  EXPECT_LT((qb * qa * p - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-15);
  EXPECT_LT((qa * p - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-15);
  EXPECT_LT(geodesic(qa * qb, from_axis_angle(Eigen::Vector3d(1, 1, 1), 2 * kPi / 3)), 1e-12);
}

TEST(So3, DeterministicForASeed) {
  Rng r1(42), r2(42);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(to_wxyz(random_uniform(r1)), to_wxyz(random_uniform(r2)));
    EXPECT_EQ(to_wxyz(random_at_angle(1.0, r1)), to_wxyz(random_at_angle(1.0, r2)));
  }
}

}  // namespace
}  // namespace reorient::so3
