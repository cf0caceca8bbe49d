// The rotation diagnostics on the analytic embedder z(R) = s·vec(R), against closed forms
// computed here from explicit rotation matrices (independently of so3.h).
#include "engine/diagnostics/rotation_diagnostics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "engine/diagnostics/embedder.h"
#include "engine/learn/student_policy.h"
#include "engine/core/rng.h"
#include "engine/geometry/mesh.h"

namespace reorient::diagnostics {
namespace {

constexpr double kScale = 2.5;

Eigen::Matrix3d rot(int axis, double deg) {
  const double t = deg * M_PI / 180, c = std::cos(t), s = std::sin(t);
  Eigen::Matrix3d R;
  if (axis == 0) R << 1, 0, 0, 0, c, -s, 0, s, c;
  if (axis == 1) R << c, 0, s, 0, 1, 0, -s, 0, c;
  if (axis == 2) R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}

Eigen::VectorXd displacement(int axis, double deg) {
  const Eigen::Matrix3d D = kScale * (rot(axis, deg) - Eigen::Matrix3d::Identity());
  Eigen::VectorXd v(9);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) v(r * 3 + c) = D(r, c);
  return v;
}

double closed_cos(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.dot(b) / (a.norm() * b.norm());
}

TEST(RotationDiagnostics, SweepEqualsTheClosedForm) {
  AnalyticEmbedder e(kScale, 32);
  SweepSettings s;
  s.step_degrees = 20;  // 0..180: 10 angles
  s.resamplings = 2;
  const SweepResult r = rotation_sweep(e, library_object("pear"), s);
  ASSERT_EQ(r.angles_deg.size(), 10u);
  EXPECT_DOUBLE_EQ(r.angles_deg.back(), 180.0);
  ASSERT_EQ(r.surfaces.size(), 3u);
  const int expect_axes[3][2] = {{0, 1}, {1, 2}, {2, 0}};
  for (int p = 0; p < 3; ++p) {
    const SweepSurface& surf = r.surfaces[p];
    EXPECT_EQ(surf.axis_x, expect_axes[p][0]);
    EXPECT_EQ(surf.axis_y, expect_axes[p][1]);
    for (std::size_t row = 0; row < 10; ++row)
      for (std::size_t col = 0; col < 10; ++col) {
        const Eigen::Matrix3d R =
            rot(surf.axis_x, r.angles_deg[col]) * rot(surf.axis_y, r.angles_deg[row]);
        const double expect = kScale * (R - Eigen::Matrix3d::Identity()).norm();
        EXPECT_NEAR(surf.mean[row][col], expect, 2e-5) << p << " " << row << " " << col;
        EXPECT_NEAR(surf.std[row][col], 0.0, 1e-5);
      }
  }
  // Along one axis: 2·sqrt(2)·s·sin(θ/2).
  EXPECT_NEAR(r.surfaces[0].mean[0][9], 2 * std::sqrt(2.0) * kScale, 2e-5);
  const json j = r.to_json(e.describe(), s);
  EXPECT_EQ(j["diagnostic"], "rotation_sweep");
  EXPECT_EQ(j["surfaces"][1]["x_axis"], "Y");
  EXPECT_EQ(j["surfaces"][1]["mean"].size(), 10u);
  EXPECT_EQ(j["embedder"]["type"], "analytic");
  EXPECT_EQ(j["settings"]["resamplings"], 2);
}

TEST(RotationDiagnostics, AxisCosinesMatchTheirClosedForms) {
  AnalyticEmbedder e(kScale, 32);
  AxisCosineSettings s;  // 10° .. 180°
  s.resamplings = 2;
  const AxisCosineResult r = axis_delta_cosine(e, library_object("pear"), s);
  ASSERT_EQ(r.angles_deg.size(), 18u);
  EXPECT_DOUBLE_EQ(r.angles_deg.front(), 10.0);
  const int pairs[3][2] = {{0, 1}, {1, 2}, {2, 0}};
  for (std::size_t t = 0; t < r.angles_deg.size(); ++t) {
    const double deg = r.angles_deg[t];
    for (int p = 0; p < 3; ++p) {
      const double expect = closed_cos(displacement(pairs[p][0], deg), displacement(pairs[p][1], deg));
      // For any two axes: (1 - cos θ) / 4.
      EXPECT_NEAR(expect, (1 - std::cos(deg * M_PI / 180)) / 4, 1e-12);
      EXPECT_NEAR(r.cross[p].mean[t], expect, 1e-5);
    }
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(r.norm[a].mean[t], 2 * std::sqrt(2.0) * kScale * std::sin(deg * M_PI / 360), 2e-5);
      if (t == 0) continue;
      const double expect = closed_cos(displacement(a, r.angles_deg[t - 1]), displacement(a, deg));
      EXPECT_NEAR(r.same[a].mean[t - 1], expect, 1e-5);
      EXPECT_GT(r.same[a].mean[t - 1], 0.99);  // same axis, adjacent angles: ≈ 1
    }
  }
  EXPECT_LT(r.cross[0].mean[0], 0.01);  // 10° about X vs Y: nearly orthogonal displacements
  const json j = r.to_json(e.describe(), s);
  EXPECT_EQ(j["same_axis"][2]["axis"], "Z");
  EXPECT_EQ(j["same_axis"][2]["mean"].size(), 17u);
  EXPECT_EQ(j["same_axis"][2]["from_deg"][0], 10.0);
  EXPECT_EQ(j["same_axis"][2]["angles_deg"][0], 20.0);
  EXPECT_EQ(j["cross_axis"][2]["axes"][0], "Z");
}

TEST(RotationDiagnostics, SymmetrySearchFindsTheClosedFormBest) {
  AnalyticEmbedder e(kScale, 32);
  SymmetrySettings s;
  s.step_degrees = 15;
  s.resamplings = 1;
  // Analytic cross-axis cosines are sqrt((1 - cos θ1)(1 - cos θ2)) / 4 <= 0.5: none >= 0.97.
  SymmetryResult r = symmetry_stress(e, library_object("scissors"), s);
  EXPECT_EQ(r.above_threshold, 0);
  EXPECT_TRUE(r.pairs.empty());
  EXPECT_NEAR(r.best.cosine, 0.5, 1e-5);
  EXPECT_DOUBLE_EQ(r.best.deg1, 180.0);
  EXPECT_DOUBLE_EQ(r.best.deg2, 180.0);
  EXPECT_NEAR(r.best.geodesic_deg, 180.0, 1e-6);  // X180 vs Y180 differ by Z180
  s.threshold = 0.45;
  s.top_k = 4;
  r = symmetry_stress(e, library_object("scissors"), s);
  int expect_above = 0;
  for (int p = 0; p < 3; ++p) {  // the closed form is the same for every axis pair
    for (double a : r.angles_deg)
      for (double b : r.angles_deg)
        if (std::sqrt((1 - std::cos(a * M_PI / 180)) * (1 - std::cos(b * M_PI / 180))) / 4 >= 0.45)
          ++expect_above;
  }
  EXPECT_EQ(r.above_threshold, expect_above);
  ASSERT_EQ(r.pairs.size(), 4u);
  for (std::size_t i = 0; i < r.pairs.size(); ++i) {
    const SymmetryPair& sp = r.pairs[i];
    EXPECT_NE(sp.axis1, sp.axis2);
    EXPECT_NEAR(sp.cosine, closed_cos(displacement(sp.axis1, sp.deg1), displacement(sp.axis2, sp.deg2)),
                1e-5);
    if (i > 0) {
      EXPECT_LE(sp.cosine, r.pairs[i - 1].cosine);
    }
  }
  const json j = r.to_json(e.describe(), s);
  EXPECT_EQ(j["pairs"].size(), 4u);
  EXPECT_EQ(j["pairs"][0]["deg1"], 180.0);
}

TEST(RotationDiagnostics, CalibrationIsMonotonicWithTheHandComputedR2) {
  AnalyticEmbedder e(kScale, 32);
  CalibrationSettings s;
  s.pairs = 200;
  const CalibrationResult r = calibration(e, library_object("tuna_can"), s);
  ASSERT_EQ(r.angle.size(), 200u);
  double lo = 10, hi = -1;
  for (std::size_t i = 0; i < r.angle.size(); ++i) {
    EXPECT_NEAR(r.distance[i], 2 * std::sqrt(2.0) * kScale * std::sin(r.angle[i] / 2), 2e-5);
    lo = std::min(lo, r.angle[i]);
    hi = std::max(hi, r.angle[i]);
  }
  EXPECT_LT(lo, 0.1);
  EXPECT_GT(hi, M_PI - 0.1);
  EXPECT_NEAR(r.spearman, 1.0, 1e-9);  // distance is a monotonic function of the angle
  // Least squares and R² by hand.
  const double n = static_cast<double>(r.angle.size());
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < r.angle.size(); ++i) mx += r.angle[i] / n, my += r.distance[i] / n;
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < r.angle.size(); ++i) {
    sxy += (r.angle[i] - mx) * (r.distance[i] - my);
    sxx += (r.angle[i] - mx) * (r.angle[i] - mx);
    syy += (r.distance[i] - my) * (r.distance[i] - my);
  }
  const double slope = sxy / sxx, intercept = my - slope * mx;
  double ss_res = 0;
  for (std::size_t i = 0; i < r.angle.size(); ++i) {
    const double e_i = r.distance[i] - (slope * r.angle[i] + intercept);
    ss_res += e_i * e_i;
  }
  const double r2 = 1 - ss_res / syy;
  EXPECT_NEAR(r.fit.slope, slope, 1e-9);
  EXPECT_NEAR(r.fit.intercept, intercept, 1e-9);
  EXPECT_NEAR(r.fit.r2, r2, 1e-9);
  EXPECT_GT(r2, 0.95);  // sin(θ/2) on [0, π] is close to linear
  EXPECT_LT(r2, 1.0 - 1e-4);
  EXPECT_NEAR(r.pearson * r.pearson, r2, 1e-9);
  // Binned means increase with the angle.
  for (std::size_t b = 1; b < r.binned.mean.size(); ++b)
    if (r.binned.count[b] > 0 && r.binned.count[b - 1] > 0) {
      EXPECT_GT(r.binned.mean[b], r.binned.mean[b - 1]);
    }
  const json j = r.to_json(e.describe(), s);
  EXPECT_EQ(j["diagnostic"], "calibration");
  EXPECT_EQ(j["distance"].size(), 200u);
  EXPECT_EQ(j["binned"]["count"].size(), 12u);
}

TEST(RotationDiagnostics, UntrainedEncoderRunsAndGridErrorsNameTheField) {
  auto enc = EncoderEmbedder::untrained(Preset::kSmall, 3, 32);
  EXPECT_EQ(enc->dim(), 128);
  AxisCosineSettings s;
  s.step_degrees = 60;
  s.resamplings = 1;
  const AxisCosineResult r = axis_delta_cosine(*enc, library_object("pear"), s);
  ASSERT_EQ(r.angles_deg.size(), 3u);
  for (int p = 0; p < 3; ++p)
    for (double c : r.cross[p].mean) EXPECT_TRUE(std::isfinite(c) && c >= -1 && c <= 1);
  for (double nrm : r.norm[0].mean) EXPECT_GT(nrm, 0.0);
  try {
    angle_grid(0, 180, 0, "config.sweep");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "config.sweep.step_degrees");
  }
}


// The student's tower as an embedder: the rotated cloud is the current block and the same
// points at the identity (moved by the goal offset) the goal block, so the embedding is the
// descriptor of exactly that fused cloud, and z(I) is the descriptor at the goal.
TEST(RotationDiagnostics, StudentEmbedderEmbedsTheFusedCloudAtItsGoal) {
  torch::manual_seed(4);
  learn::StudentPolicy student(133, 20, learn::student_preset(Preset::kSmall));
  StudentEmbedder emb(student, 64, {{"type", "student"}}, 8);
  EXPECT_EQ(emb.dim(), 64);
  EXPECT_EQ(emb.num_points(), 64);
  Rng rng(1);
  const PointCloud base = sample_surface(library_object("rubiks_cube").mesh, 64, rng);
  const so3::Quat q = axis_rotation(1, 50);
  const Eigen::MatrixXd z = embed_rotations(emb, base, {so3::Quat::Identity(), q}, 8);
  // By hand: [base rotated by q ; base + offset].
  PointCloud cur = base;
  rotate(&cur, q);
  torch::Tensor fused = torch::empty({1, 128, 6});
  std::copy(cur.data(), cur.data() + 64 * 6, fused.data_ptr<float>());
  std::copy(base.data(), base.data() + 64 * 6, fused.data_ptr<float>() + 64 * 6);
  const auto& off = student->config().goal_offset;
  for (int i = 64; i < 128; ++i)
    for (int k = 0; k < 3; ++k) fused[0][i][k] += static_cast<float>(off[k]);
  torch::NoGradGuard ng;
  const torch::Tensor d = student->descriptor(fused, torch::ones({1, 128}, torch::kUInt8));
  for (int k = 0; k < 64; ++k) EXPECT_NEAR(z(1, k), d[0][k].item<double>(), 1e-4) << k;
  EXPECT_GT((z.row(1) - z.row(0)).norm(), 1e-4);  // a rotation moves it
}

}  // namespace
}  // namespace reorient::diagnostics
