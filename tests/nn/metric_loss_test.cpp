#include "engine/nn/metric_loss.h"

#include <gtest/gtest.h>

#include <cmath>

namespace reorient::nn {
namespace {

constexpr double kPi = 3.14159265358979323846;

torch::Tensor random_unit_quaternions(int64_t n, torch::Dtype dtype = torch::kDouble) {
  const torch::Tensor q = torch::randn({n, 4}, dtype);
  return q / q.norm(2, -1, true);
}

// Hamilton product of (n, 4) wxyz tensors, written out (independent of the code under test).
torch::Tensor qmul(const torch::Tensor& a, const torch::Tensor& b) {
  const auto aw = a.select(1, 0), ax = a.select(1, 1), ay = a.select(1, 2), az = a.select(1, 3);
  const auto bw = b.select(1, 0), bx = b.select(1, 1), by = b.select(1, 2), bz = b.select(1, 3);
  return torch::stack(
      {aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
       aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw},
      1);
}

// Rotations by `angle` about random axes, (n, 4).
torch::Tensor axis_angle(int64_t n, double angle, torch::Dtype dtype = torch::kDouble) {
  torch::Tensor axis = torch::randn({n, 3}, torch::kDouble);
  axis = axis / axis.norm(2, -1, true);
  return torch::cat(
             {torch::full({n, 1}, std::cos(angle / 2), torch::kDouble), axis * std::sin(angle / 2)},
             1)
      .to(dtype);
}

TEST(GeodesicAngle, MatchesTwoAcosAbsDotOnRandomPairs) {
  torch::manual_seed(1);
  const torch::Tensor q1 = random_unit_quaternions(2000), q2 = random_unit_quaternions(2000);
  const torch::Tensor theta = geodesic_angle(q1, q2);
  ASSERT_EQ(theta.sizes(), (std::vector<int64_t>{2000}));
  const torch::Tensor reference = 2 * torch::acos((q1 * q2).sum(1).abs().clamp_max(1.0));
  EXPECT_LT((theta - reference).abs().max().item<double>(), 1e-10);
  EXPECT_GE(theta.min().item<double>(), 0.0);
  EXPECT_LE(theta.max().item<double>(), kPi);
  // The metric is symmetric and blind to the sign (double cover) and the scale of q.
  EXPECT_LT((geodesic_angle(q2, q1) - theta).abs().max().item<double>(), 1e-12);
  EXPECT_LT((geodesic_angle(-3.0 * q1, 0.5 * q2) - theta).abs().max().item<double>(), 1e-12);
  EXPECT_LT(geodesic_angle(q1, -q1).abs().max().item<double>(), 1e-7);
}

TEST(GeodesicAngle, ExactForTinyAnglesWhereAcosIsBlind) {
  torch::manual_seed(2);
  const torch::Tensor identity =
      torch::tensor({1.0, 0.0, 0.0, 0.0}, torch::kDouble).repeat({64, 1});
  for (double angle : {1e-12, 1e-9, 1e-6, 1e-3}) {
    const torch::Tensor dq = axis_angle(64, angle);
    // Against the identity the relative quaternion is dq itself: exact to rounding.
    const torch::Tensor from_identity = geodesic_angle(identity, dq);
    EXPECT_LT(((from_identity - angle).abs() / angle).max().item<double>(), 1e-12) << angle;
    // From a random base rotation: only rounding of the product (≈1e-16 absolute) remains.
    const torch::Tensor base = random_unit_quaternions(64);
    const torch::Tensor composed = geodesic_angle(base, qmul(base, dq));
    EXPECT_LT((composed - angle).abs().max().item<double>(), 1e-14 + 1e-9 * angle) << angle;
  }
  // 2·acos|dot| cannot resolve 1e-9 rad: the dot rounds to 1 (or within 1 ulp).
  const torch::Tensor dq = axis_angle(64, 1e-9);
  const torch::Tensor via_acos = 2 * torch::acos((identity * dq).sum(1).abs().clamp_max(1.0));
  EXPECT_GT((via_acos - 1e-9).abs().max().item<double>(), 0.5e-9);
  // float32: 1e-4 rad is still resolved (acos would return 0 there).
  const torch::Tensor dq32 = axis_angle(64, 1e-4, torch::kFloat);
  const torch::Tensor f32 = geodesic_angle(identity.to(torch::kFloat), dq32);
  EXPECT_LT(((f32 - 1e-4f).abs() / 1e-4f).max().item<float>(), 1e-3f);
}

TEST(GeodesicAngle, HalfTurnIsPi) {
  torch::manual_seed(3);
  const torch::Tensor base = random_unit_quaternions(32);
  const torch::Tensor theta = geodesic_angle(base, qmul(base, axis_angle(32, kPi)));
  EXPECT_LT((theta - kPi).abs().max().item<double>(), 1e-12);
}

TEST(GeodesicAngle, FiniteGradientAtIdenticalAndOppositeRotations) {
  torch::manual_seed(4);
  const torch::Tensor base = random_unit_quaternions(8);
  for (const torch::Tensor& other : {base, qmul(base, axis_angle(8, kPi))}) {
    torch::Tensor q1 = base.clone().requires_grad_();
    torch::Tensor q2 = other.clone().requires_grad_();
    geodesic_angle(q1, q2).sum().backward();
    EXPECT_TRUE(torch::isfinite(q1.grad()).all().item<bool>());
    EXPECT_TRUE(torch::isfinite(q2.grad()).all().item<bool>());
  }
}

TEST(GeodesicAngle, RejectsBadInput) {
  const torch::Tensor q = random_unit_quaternions(3);
  EXPECT_THROW(geodesic_angle(q, q.slice(1, 0, 3)), c10::Error);
  EXPECT_THROW(geodesic_angle(q, q.slice(0, 0, 2)), c10::Error);
  EXPECT_THROW(geodesic_angle(q, torch::zeros({3, 4}, torch::kDouble)), c10::Error);
  EXPECT_THROW(geodesic_angle(q, q.to(torch::kFloat)), c10::Error);
}

TEST(SafeNorm, ExactValueAndZeroGradientAtZero) {
  torch::Tensor x =
      torch::tensor({3.0, 4.0, 0.0, 0.0}, torch::kDouble).view({2, 2}).requires_grad_();
  const torch::Tensor n = safe_norm(x, 1);
  EXPECT_DOUBLE_EQ(n[0].item<double>(), 5.0);
  EXPECT_DOUBLE_EQ(n[1].item<double>(), 0.0);
  n.sum().backward();
  EXPECT_TRUE(torch::allclose(x.grad()[0], torch::tensor({0.6, 0.8}, torch::kDouble)));
  EXPECT_TRUE(torch::equal(x.grad()[1], torch::zeros({2}, torch::kDouble)));
}

TEST(MetricLoss, ValueIsMeanSquaredDistanceError) {
  torch::manual_seed(5);
  const torch::Tensor z1 = torch::randn({6, 128}), z2 = torch::randn({6, 128});
  const torch::Tensor angle = torch::rand({6}) * kPi;
  const torch::Tensor expected = ((z1 - z2).norm(2, 1) - angle).pow(2).mean();
  EXPECT_NEAR(metric_loss(z1, z2, angle).item<float>(), expected.item<float>(), 1e-4);
  EXPECT_EQ(metric_loss(z1, z2, angle).dim(), 0);
}

TEST(MetricLoss, FiniteGradientsAtIdenticalEmbeddingsAngleZeroAndPi) {
  torch::manual_seed(6);
  const torch::Tensor z = torch::randn({4, 16});
  const torch::Tensor distinct = z + torch::randn({4, 16});
  for (double a : {0.0, kPi}) {
    for (bool identical : {true, false}) {
      torch::Tensor z1 = z.clone().requires_grad_();
      torch::Tensor z2 = (identical ? z : distinct).clone().requires_grad_();
      const torch::Tensor angle = torch::full({4}, a);
      const torch::Tensor loss = metric_loss(z1, z2, angle);
      loss.backward();
      ASSERT_TRUE(torch::isfinite(loss).item<bool>());
      ASSERT_TRUE(torch::isfinite(z1.grad()).all().item<bool>()) << a << " " << identical;
      ASSERT_TRUE(torch::isfinite(z2.grad()).all().item<bool>()) << a << " " << identical;
      if (identical) {
        EXPECT_NEAR(loss.item<float>(), a * a, 1e-5);
      } else {
        // dL/dz1 = 2 (d − θ) / B · (z1 − z2) / d, and dL/dz2 = −dL/dz1.
        const torch::Tensor diff = z - distinct;
        const torch::Tensor d = diff.norm(2, 1, true);
        const torch::Tensor expected = 2 * (d - a) / 4 * diff / d;
        EXPECT_TRUE(torch::allclose(z1.grad(), expected, 1e-4, 1e-6));
        EXPECT_TRUE(torch::allclose(z2.grad(), -expected, 1e-4, 1e-6));
      }
    }
  }
}

TEST(MetricLoss, RejectsMismatchedShapes) {
  const torch::Tensor z = torch::randn({4, 8});
  EXPECT_THROW(metric_loss(z, z.slice(0, 0, 3), torch::zeros({4})), c10::Error);
  EXPECT_THROW(metric_loss(z, z, torch::zeros({3})), c10::Error);
  EXPECT_THROW(metric_loss(z.view({-1}), z.view({-1}), torch::zeros({32})), c10::Error);
}

}  // namespace
}  // namespace reorient::nn
