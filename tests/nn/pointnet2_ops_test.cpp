// PointNet++ primitives against plain-loop references that spell out the conventions of
// pointnet2_ops.h (lowest-index ties, d² < r², first K in index order, padding with the first hit).
#include "engine/nn/pointnet2_ops.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "engine/core/isa.h"
#include "engine/nn/pointnet2_kernels.h"

namespace reorient::nn {
namespace {

template <typename T>
T sq_dist(const T* a, const T* b) {
  const T dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

// FPS without a running minimum: every step recomputes each point's distance to the whole
// selected set, O(M²·N). Ties go to the lowest index.
template <typename T>
std::vector<int64_t> fps_reference(const T* pts, int64_t n, int64_t m, int64_t start) {
  std::vector<int64_t> sel{start};
  while (static_cast<int64_t>(sel.size()) < m) {
    T best = -1;
    int64_t best_j = 0;
    for (int64_t j = 0; j < n; ++j) {
      T d = std::numeric_limits<T>::infinity();
      for (int64_t s : sel) d = std::min(d, sq_dist(pts + 3 * j, pts + 3 * s));
      if (d > best) {
        best = d;
        best_j = j;
      }
    }
    sel.push_back(best_j);
  }
  return sel;
}

// All points strictly inside the ball in index order; the first k, padded with the first; an empty
// ball gives k copies of the nearest point.
template <typename T>
std::vector<int64_t> ball_reference(const T* pts, int64_t n, const T* centre, double radius,
                                    int64_t k) {
  const T r2 = static_cast<T>(radius * radius);
  std::vector<int64_t> inside;
  for (int64_t j = 0; j < n; ++j)
    if (sq_dist(pts + 3 * j, centre) < r2) inside.push_back(j);
  if (inside.empty()) {
    int64_t nearest = 0;
    for (int64_t j = 1; j < n; ++j)
      if (sq_dist(pts + 3 * j, centre) < sq_dist(pts + 3 * nearest, centre)) nearest = j;
    return std::vector<int64_t>(k, nearest);
  }
  std::vector<int64_t> out(k, inside[0]);
  for (int64_t i = 0; i < k && i < static_cast<int64_t>(inside.size()); ++i) out[i] = inside[i];
  return out;
}

// Forces an ISA path of the kernels (isa.h) for a scope, restoring the one before.
struct ForcedIsa {
  explicit ForcedIsa(Isa isa) : previous(active_isa()) { force_isa(isa); }
  ~ForcedIsa() { force_isa(previous); }
  Isa previous;
};

std::vector<int64_t> row(const torch::Tensor& t) {
  const torch::Tensor c = t.contiguous();
  return {c.data_ptr<int64_t>(), c.data_ptr<int64_t>() + c.numel()};
}

torch::Tensor cloud(std::vector<float> xyz) {
  const int64_t n = static_cast<int64_t>(xyz.size()) / 3;
  return torch::tensor(xyz).view({1, n, 3});
}

// Every ISA path the CPU runs (baseline, AVX2, AVX-512) returns the reference's indices.
TEST(FarthestPointSample, MatchesBruteForceFloatAndDoubleOnEveryIsaPath) {
  for (Isa isa : available_isas()) {
    SCOPED_TRACE(isa_name(isa));
    ForcedIsa forced(isa);
    torch::manual_seed(1);
    for (auto dtype : {torch::kFloat, torch::kDouble}) {
      const torch::Tensor xyz = torch::randn({3, 200, 3}, dtype);
      const torch::Tensor idx = farthest_point_sample(xyz, 50);
      ASSERT_EQ(idx.sizes(), (std::vector<int64_t>{3, 50}));
      ASSERT_EQ(idx.scalar_type(), torch::kLong);
      for (int64_t b = 0; b < 3; ++b) {
        const torch::Tensor c = xyz[b].contiguous();
        const auto expected = dtype == torch::kFloat
                                  ? fps_reference(c.data_ptr<float>(), 200, 50, 0)
                                  : fps_reference(c.data_ptr<double>(), 200, 50, 0);
        EXPECT_EQ(row(idx[b]), expected) << "cloud " << b;
      }
    }
  }
}

TEST(FarthestPointSample, StartsAtZeroAndBreaksTiesByLowestIndex) {
  // 1 and 3 coincide, as do 0 and 4; 1, 2, 3 are equally far from 0.
  const torch::Tensor xyz = cloud({0, 0, 0, 1, 0, 0, -1, 0, 0, 1, 0, 0, 0, 0, 0});
  // 0 first; 1 wins the three-way tie; 2 is then farthest; every remaining distance is 0 and the
  // lowest index among them (0) is repeated.
  EXPECT_EQ(row(farthest_point_sample(xyz, 5)), (std::vector<int64_t>{0, 1, 2, 0, 0}));
  const torch::Tensor c = xyz[0].contiguous();
  EXPECT_EQ(row(farthest_point_sample(xyz, 5)), fps_reference(c.data_ptr<float>(), 5, 5, 0));
}

TEST(FarthestPointSample, DuplicatedCloudMatchesBruteForce) {
  torch::manual_seed(2);
  const torch::Tensor base = torch::rand({1, 16, 3});
  // Every point three times, shuffled, plus exact duplicates of the start point.
  torch::Tensor xyz = torch::cat({base, base, base}, 1);
  xyz = xyz.index_select(1, torch::randperm(48));
  const torch::Tensor idx = farthest_point_sample(xyz, 30);
  const torch::Tensor c = xyz[0].contiguous();
  EXPECT_EQ(row(idx), fps_reference(c.data_ptr<float>(), 48, 30, 0));
  // After the 16 distinct locations are used up, picks repeat a location already taken.
  const torch::Tensor picked = gather_points(xyz, idx)[0].contiguous();
  std::set<std::array<float, 3>> locations;
  for (int64_t i = 0; i < 30; ++i) {
    const float* p = picked.data_ptr<float>() + 3 * i;
    locations.insert({p[0], p[1], p[2]});
    if (i == 15) {
      EXPECT_EQ(locations.size(), 16u) << "the first 16 picks are the 16 locations";
    }
  }
  EXPECT_EQ(locations.size(), 16u);
}

TEST(FarthestPointSample, RandomStartIsSeededAndFollowsTheSameRule) {
  torch::manual_seed(3);
  const torch::Tensor xyz = torch::randn({16, 64, 3});
  const torch::Tensor a = farthest_point_sample(xyz, 10, FpsOptions::random(7));
  const torch::Tensor b = farthest_point_sample(xyz, 10, FpsOptions::random(7));
  EXPECT_TRUE(torch::equal(a, b));
  EXPECT_GT((a.select(1, 0) != 0).sum().item<int64_t>(), 0) << "16 random starts all at 0";
  for (int64_t i = 0; i < 16; ++i) {
    const torch::Tensor c = xyz[i].contiguous();
    EXPECT_EQ(row(a[i]), fps_reference(c.data_ptr<float>(), 64, 10, a[i][0].item<int64_t>()));
  }
}

TEST(FarthestPointSample, RejectsBadArguments) {
  const torch::Tensor xyz = torch::rand({2, 8, 3});
  EXPECT_THROW(farthest_point_sample(xyz, 0), c10::Error);
  EXPECT_THROW(farthest_point_sample(xyz, 9), c10::Error);
  EXPECT_THROW(farthest_point_sample(torch::rand({2, 8, 2}), 4), c10::Error);
  EXPECT_THROW(farthest_point_sample(torch::ones({2, 8, 3}, torch::kInt), 4), c10::Error);
  torch::Tensor bad = xyz.clone();
  bad[1][3][2] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(farthest_point_sample(bad, 4), c10::Error);
}

TEST(Pointnet2Dispatch, CudaWithoutCudaBuildIsAClearError) {
  EXPECT_NO_THROW(detail::pointnet2_ops(c10::Device(c10::kCPU)));
#ifndef REORIENT_WITH_CUDA
  try {
    detail::pointnet2_ops(c10::Device(c10::kCUDA, 0));
    FAIL() << "a CUDA device was accepted without CUDA kernels";
  } catch (const c10::Error& e) {
    EXPECT_NE(std::string(e.what()).find("REORIENT_WITH_CUDA"), std::string::npos) << e.what();
  }
#endif
}

TEST(BallQuery, HandMadeCases) {
  // Points on the x axis at 0, 10, 0.3, 20, 0.1, 0.2, 0.05 and one exactly on the sphere (0.5).
  const torch::Tensor xyz =
      cloud({0, 0, 0, 10, 0, 0, .3f, 0, 0, 20, 0, 0, .1f, 0, 0, .2f, 0, 0, .05f, 0, 0, .5f, 0, 0});
  auto query = [&](int64_t centre, double r, int64_t k) {
    return row(ball_query(xyz, xyz.index_select(1, torch::tensor({centre})), r, k));
  };
  // Only the centre itself inside: every slot is the centre.
  EXPECT_EQ(query(1, 1.0, 4), (std::vector<int64_t>{1, 1, 1, 1}));
  EXPECT_EQ(query(3, 1.0, 3), (std::vector<int64_t>{3, 3, 3}));
  // Fewer than K inside: index order, padded with the first found (0, not the centre 4).
  EXPECT_EQ(query(4, 0.12, 6), (std::vector<int64_t>{0, 4, 5, 6, 0, 0}));
  // More than K inside: the first K in index order (6 is the nearest to 0 but comes last).
  EXPECT_EQ(query(0, 0.45, 3), (std::vector<int64_t>{0, 2, 4}));
  // d² == r² is outside (strict test): 0.5 = r exactly for the point at x = 0.5.
  EXPECT_EQ(query(0, 0.5, 8), (std::vector<int64_t>{0, 2, 4, 5, 6, 0, 0, 0}));
  EXPECT_EQ(query(0, 0.5000001, 8), (std::vector<int64_t>{0, 2, 4, 5, 6, 7, 0, 0}));
  // A foreign centre with an empty ball: the nearest point fills the row.
  const torch::Tensor far = torch::tensor({19.f, 0.f, 0.f}).view({1, 1, 3});
  EXPECT_EQ(row(ball_query(xyz, far, 0.1, 2)), (std::vector<int64_t>{3, 3}));
}

TEST(BallQuery, MatchesBruteForceOnEveryIsaPath) {
  for (Isa isa : available_isas()) {
    SCOPED_TRACE(isa_name(isa));
    ForcedIsa forced(isa);
    torch::manual_seed(4);
    for (auto dtype : {torch::kFloat, torch::kDouble}) {
      const torch::Tensor xyz = torch::rand({2, 300, 3}, dtype);
      // FPS centres (members of the cloud) plus foreign random centres, some with empty balls.
      const torch::Tensor centres = torch::cat(
          {gather_points(xyz, farthest_point_sample(xyz, 40)), torch::rand({2, 20, 3}, dtype) * 3},
          1);
      for (double r : {0.05, 0.2, 0.6}) {
        const torch::Tensor idx = ball_query(xyz, centres, r, 16);
        ASSERT_EQ(idx.sizes(), (std::vector<int64_t>{2, 60, 16}));
        for (int64_t b = 0; b < 2; ++b) {
          const torch::Tensor p = xyz[b].contiguous();
          const torch::Tensor c = centres[b].contiguous();
          for (int64_t m = 0; m < 60; ++m) {
            const auto expected =
                dtype == torch::kFloat
                    ? ball_reference(p.data_ptr<float>(), 300, c.data_ptr<float>() + 3 * m, r, 16)
                    : ball_reference(p.data_ptr<double>(), 300, c.data_ptr<double>() + 3 * m, r,
                                     16);
            ASSERT_EQ(row(idx[b][m]), expected) << "r " << r << " cloud " << b << " centre " << m;
          }
        }
      }
    }
  }
}

TEST(BallQuery, RejectsBadArguments) {
  const torch::Tensor xyz = torch::rand({2, 8, 3});
  const torch::Tensor c = xyz.slice(1, 0, 2);
  EXPECT_THROW(ball_query(xyz, c, 0.0, 4), c10::Error);
  EXPECT_THROW(ball_query(xyz, c, -1.0, 4), c10::Error);
  EXPECT_THROW(ball_query(xyz, c, 0.1, 0), c10::Error);
  EXPECT_THROW(ball_query(xyz, c.slice(0, 0, 1), 0.1, 4), c10::Error);
  EXPECT_THROW(ball_query(xyz, c.to(torch::kDouble), 0.1, 4), c10::Error);
}

TEST(Pointnet2Ops, BatchedEqualsPerSample) {
  torch::manual_seed(5);
  // Large enough that the batched calls split across threads (see the kernels' grain sizes);
  // the single-cloud calls run inline.
  const int64_t b = 6, n = 1024, m = 128, k = 24;
  const torch::Tensor xyz = torch::randn({b, n, 3});
  const torch::Tensor feats = torch::randn({b, n, 5});
  const torch::Tensor idx = farthest_point_sample(xyz, m);
  const torch::Tensor centres = gather_points(xyz, idx);
  const torch::Tensor nbr = ball_query(xyz, centres, 0.5, k);
  const torch::Tensor grouped = group_relative(xyz, centres, feats, nbr);
  for (int64_t i = 0; i < b; ++i) {
    const auto s = torch::indexing::Slice(i, i + 1);
    const torch::Tensor x1 = xyz.index({s}), f1 = feats.index({s});
    const torch::Tensor i1 = farthest_point_sample(x1, m);
    EXPECT_TRUE(torch::equal(i1, idx.index({s})));
    const torch::Tensor c1 = gather_points(x1, i1);
    EXPECT_TRUE(torch::equal(c1, centres.index({s})));
    const torch::Tensor n1 = ball_query(x1, c1, 0.5, k);
    EXPECT_TRUE(torch::equal(n1, nbr.index({s})));
    EXPECT_TRUE(torch::equal(group_relative(x1, c1, f1, n1), grouped.index({s})));
  }
  // The first centre of every cloud is index 0 and distinct clouds give distinct samples.
  EXPECT_TRUE(torch::equal(idx.select(1, 0), torch::zeros({b}, torch::kLong)));
  EXPECT_FALSE(torch::equal(idx[0], idx[1]));
}

TEST(GroupRelative, RelativeXyzFirstThenFeatures) {
  torch::manual_seed(6);
  const torch::Tensor xyz = torch::randn({2, 20, 3});
  const torch::Tensor feats = torch::randn({2, 20, 4});
  const torch::Tensor centres = gather_points(xyz, farthest_point_sample(xyz, 5));
  const torch::Tensor nbr = ball_query(xyz, centres, 1.5, 6);
  const torch::Tensor g = group_relative(xyz, centres, feats, nbr);
  ASSERT_EQ(g.sizes(), (std::vector<int64_t>{2, 5, 6, 7}));
  const torch::Tensor g3 = group_relative(xyz, centres, torch::Tensor(), nbr);
  ASSERT_EQ(g3.sizes(), (std::vector<int64_t>{2, 5, 6, 3}));
  for (int64_t b = 0; b < 2; ++b)
    for (int64_t m = 0; m < 5; ++m)
      for (int64_t k = 0; k < 6; ++k) {
        const int64_t j = nbr[b][m][k].item<int64_t>();
        EXPECT_TRUE(torch::allclose(g[b][m][k].slice(0, 0, 3), xyz[b][j] - centres[b][m]));
        EXPECT_TRUE(torch::equal(g[b][m][k].slice(0, 3), feats[b][j]));
        EXPECT_TRUE(torch::equal(g3[b][m][k], g[b][m][k].slice(0, 0, 3)));
      }
  EXPECT_THROW(gather_points(feats, nbr + 20), c10::Error);
  EXPECT_THROW(gather_points(feats, nbr - 1 - nbr.max()), c10::Error);
}

// The fused gather − centre against the composed ATen ops (index_select, broadcast subtraction)
// in double, forward and both gradients, at one and two threads (bit-identical to each other:
// the scatter runs in a fixed order). 70 channels make two scatter blocks, and the sizes cross
// the parallel thresholds.
TEST(GatherMinusCentre, MatchesTheComposedOpsAndIsDeterministicAcrossThreads) {
  torch::manual_seed(8);
  const auto opt = torch::TensorOptions().dtype(torch::kDouble);
  const torch::Tensor xyz = torch::randn({3, 300, 3}, opt);
  const torch::Tensor centres = gather_points(xyz, farthest_point_sample(xyz, 64));
  const torch::Tensor nbr = ball_query(xyz, centres, 0.8, 16);  // padded rows repeat an index
  const torch::Tensor values0 = torch::randn({3, 300, 70}, opt);
  const torch::Tensor shift0 = torch::randn({3, 64, 70}, opt);
  const torch::Tensor dy = torch::randn({3, 64, 16, 70}, opt);
  auto run = [&](bool fused) {
    torch::Tensor v = values0.clone().requires_grad_(true);
    torch::Tensor s = shift0.clone().requires_grad_(true);
    const torch::Tensor y = fused ? gather_minus_centre(v, s, nbr)
                                  : gather_points(v, nbr) - s.unsqueeze(2);
    y.backward(dy);
    return std::array<torch::Tensor, 3>{y.detach(), v.grad(), s.grad()};
  };
  const int saved = at::get_num_threads();
  at::set_num_threads(1);
  const auto ref = run(false);
  const auto one = run(true);
  at::set_num_threads(2);
  const auto two = run(true);
  at::set_num_threads(saved);
  EXPECT_TRUE(torch::equal(one[0], ref[0]));
  EXPECT_TRUE(torch::allclose(one[1], ref[1], 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(one[2], ref[2], 1e-12, 1e-12));
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(torch::equal(one[i], two[i])) << i;
  // Only the requested gradient is computed.
  torch::Tensor v = values0.clone().requires_grad_(true);
  gather_minus_centre(v, shift0, nbr).backward(dy);
  EXPECT_TRUE(torch::allclose(v.grad(), ref[1], 1e-12, 1e-12));
}

TEST(GatherMinusCentre, RejectsMismatchedShapes) {
  const torch::Tensor values = torch::randn({2, 10, 4});
  const torch::Tensor idx = torch::zeros({2, 3, 5}, torch::kLong);
  EXPECT_THROW(gather_minus_centre(values, torch::randn({2, 3, 5}), idx), c10::Error);
  EXPECT_THROW(gather_minus_centre(values, torch::randn({2, 4, 4}), idx), c10::Error);
  EXPECT_THROW(gather_minus_centre(values, torch::randn({2, 3, 4}, torch::kDouble), idx),
               c10::Error);
  EXPECT_THROW(gather_minus_centre(values, torch::randn({2, 3, 4}), idx + 10), c10::Error);
  EXPECT_EQ(gather_minus_centre(values, torch::randn({2, 3, 4}), idx).sizes(),
            (std::vector<int64_t>{2, 3, 5, 4}));
}

// Central differences of a scalar function against autograd, element by element (double).
void expect_gradient_matches(const std::function<torch::Tensor()>& f, torch::Tensor& x,
                             const char* name) {
  x.mutable_grad() = torch::Tensor();
  f().backward();
  const torch::Tensor analytic = x.grad().clone();
  ASSERT_TRUE(analytic.defined()) << name;
  const double h = 1e-6;
  torch::NoGradGuard no_grad;
  auto flat = x.view({-1});
  double max_abs = 0;
  for (int64_t i = 0; i < flat.numel(); ++i) {
    const double v = flat[i].item<double>();
    flat[i] = v + h;
    const double up = f().item<double>();
    flat[i] = v - h;
    const double down = f().item<double>();
    flat[i] = v;
    const double numeric = (up - down) / (2 * h);
    const double a = analytic.view({-1})[i].item<double>();
    EXPECT_NEAR(a, numeric, 1e-6 * (1 + std::abs(numeric))) << name << " element " << i;
    max_abs = std::max(max_abs, std::abs(a));
  }
  EXPECT_GT(max_abs, 1e-3) << name << ": the gradient is zero everywhere";
}

TEST(GroupRelative, DoublePrecisionGradientCheckThroughAnMlp) {
  torch::manual_seed(7);
  const auto opt = torch::TensorOptions().dtype(torch::kDouble);
  torch::Tensor xyz = torch::randn({2, 10, 3}, opt).requires_grad_();
  torch::Tensor feats = torch::randn({2, 10, 2}, opt).requires_grad_();
  // Indices are piecewise constant in xyz; fix them and differentiate the rest.
  const torch::Tensor centre_idx = farthest_point_sample(xyz, 4);
  const torch::Tensor nbr = ball_query(xyz, gather_points(xyz, centre_idx), 1.2, 5);
  const torch::Tensor w1 = torch::randn({5, 8}, opt), b1 = torch::randn({8}, opt);
  const torch::Tensor w2 = torch::randn({8, 3}, opt), mix = torch::randn({2, 4, 3}, opt);
  auto f = [&] {
    const torch::Tensor centres = gather_points(xyz, centre_idx);
    const torch::Tensor g = group_relative(xyz, centres, feats, nbr);           // (2, 4, 5, 5)
    const torch::Tensor h = torch::tanh(torch::matmul(g, w1) + b1).matmul(w2);  // (2, 4, 5, 3)
    return (h.amax(2) * mix).sum();                                             // max over K
  };
  expect_gradient_matches(f, feats, "features");
  expect_gradient_matches(f, xyz, "xyz");
}

}  // namespace
}  // namespace reorient::nn
