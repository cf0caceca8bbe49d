#include "engine/nn/batch_norm_relu.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include "engine/nn/threads.h"

namespace reorient::nn {
namespace {

struct Outcome {
  torch::Tensor z, dy, dweight, dbias, running_mean, running_var, batches;
};

// One forward + backward of either the fused op or the ATen composition it replaces, on a
// BatchNorm1d built from a fixed seed (γ with mixed signs, so both branches of the max occur).
Outcome run(const torch::Tensor& y0, const torch::Tensor& dz, int64_t k, bool training,
            bool fused, torch::nn::BatchNorm1dOptions options = torch::nn::BatchNorm1dOptions(0)) {
  const int64_t c = y0.size(1);
  if (options.num_features() == 0) options = torch::nn::BatchNorm1dOptions(c);
  torch::nn::BatchNorm1d bn(options);
  bn->to(y0.scalar_type());
  {
    torch::NoGradGuard g;
    torch::manual_seed(7);
    if (bn->weight.defined()) {
      bn->weight.copy_(torch::randn({c}, y0.options()));
      bn->bias.copy_(torch::randn({c}, y0.options()) * 0.5);
    }
    if (bn->running_mean.defined()) {
      bn->running_mean.copy_(torch::randn({c}, y0.options()) * 0.1);
      bn->running_var.copy_(torch::rand({c}, y0.options()) + 0.5);
    }
  }
  bn->train(training);
  torch::Tensor y = y0.clone().requires_grad_(true);
  torch::Tensor z;
  if (fused) {
    z = k > 0 ? batch_norm_relu_max(y, *bn, k) : batch_norm_relu(y, *bn);
  } else {
    z = torch::relu(bn->forward(y));
    if (k > 0) z = std::get<0>(z.view({y.size(0) / k, k, c}).max(1));
  }
  z.backward(dz);
  Outcome o{z.detach(), y.grad()};
  if (bn->weight.defined()) {
    o.dweight = bn->weight.grad();
    o.dbias = bn->bias.grad();
  }
  if (bn->running_mean.defined()) {
    o.running_mean = bn->running_mean.clone();
    o.running_var = bn->running_var.clone();
    o.batches = bn->num_batches_tracked.clone();
  }
  return o;
}

void expect_same(const Outcome& a, const Outcome& b, double tol, const std::string& what) {
  EXPECT_TRUE(torch::allclose(a.z, b.z, tol, tol)) << what << ": output";
  EXPECT_TRUE(torch::allclose(a.dy, b.dy, tol, tol)) << what << ": dy";
  ASSERT_EQ(a.dweight.defined(), b.dweight.defined()) << what;
  if (a.dweight.defined()) {
    EXPECT_TRUE(torch::allclose(a.dweight, b.dweight, tol, tol)) << what << ": dγ";
    EXPECT_TRUE(torch::allclose(a.dbias, b.dbias, tol, tol)) << what << ": dβ";
  }
  ASSERT_EQ(a.running_mean.defined(), b.running_mean.defined()) << what;
  if (a.running_mean.defined()) {
    EXPECT_TRUE(torch::allclose(a.running_mean, b.running_mean, tol, tol)) << what << ": mean";
    EXPECT_TRUE(torch::allclose(a.running_var, b.running_var, tol, tol)) << what << ": var";
    EXPECT_TRUE(torch::equal(a.batches, b.batches)) << what << ": num_batches_tracked";
  }
}

class BatchNormReluTest : public ::testing::Test {
 protected:
  void SetUp() override { saved_ = at::get_num_threads(); }
  void TearDown() override { at::set_num_threads(saved_); }
  int saved_ = 1;
};

TEST_F(BatchNormReluTest, MatchesBatchNorm1dThenReluInDouble) {
  torch::manual_seed(0);
  // 3000 × 24: above the size at which the passes are split over threads. A mean far from zero
  // exercises the shifted one-pass variance.
  const torch::Tensor y = torch::randn({3000, 24}, torch::kDouble) * 2 + 5;
  const torch::Tensor dz = torch::randn({3000, 24}, torch::kDouble);
  for (int threads : {1, 2}) {
    set_torch_threads(threads);
    for (bool training : {true, false}) {
      const std::string what = std::string(training ? "train" : "eval") + ", threads " +
                               std::to_string(threads);
      expect_same(run(y, dz, 0, training, true), run(y, dz, 0, training, false), 1e-9, what);
    }
  }
}

TEST_F(BatchNormReluTest, PooledMatchesTheMaxOverGroupsInDouble) {
  set_torch_threads(2);
  torch::manual_seed(1);
  const int64_t k = 16;
  const torch::Tensor y = torch::randn({256 * k, 20}, torch::kDouble);
  const torch::Tensor dz = torch::randn({256, 20}, torch::kDouble);
  for (bool training : {true, false})
    expect_same(run(y, dz, k, training, true), run(y, dz, k, training, false), 1e-9,
                training ? "train" : "eval");
  // k = 1: the max over one row is the row.
  const torch::Tensor y1 = torch::randn({300, 5}, torch::kDouble);
  const torch::Tensor dz1 = torch::randn({300, 5}, torch::kDouble);
  expect_same(run(y1, dz1, 1, true, true), run(y1, dz1, 0, true, false), 1e-9, "k = 1");
}

TEST_F(BatchNormReluTest, FloatInputsAgreeToFloatRounding) {
  set_torch_threads(2);
  torch::manual_seed(2);
  const torch::Tensor y = torch::randn({8192, 32});
  const torch::Tensor dz = torch::randn({8192, 32});
  expect_same(run(y, dz, 0, true, true), run(y, dz, 0, true, false), 1e-4, "rows");
  const torch::Tensor dzp = torch::randn({256, 32});
  expect_same(run(y, dzp, 32, true, true), run(y, dzp, 32, true, false), 1e-4, "pooled");
}

// Padding slots repeat a neighbour, so a group holds identical rows; the gradient goes to the
// first of them, as at::max's does. A channel that is negative everywhere pools to 0 with no
// gradient.
TEST_F(BatchNormReluTest, TiesGoToTheFirstRowAndRectifiedChannelsGetNoGradient) {
  set_torch_threads(1);
  const int64_t k = 4, groups = 3;
  torch::Tensor y = torch::randn({groups * k, 2}, torch::kDouble);
  y[0] = y[2];  // group 0: rows 0 and 2 equal
  y[1] = y[2];
  y[3] = y[2] + 10;  // row 3 is the max of channel 0 and 1 (for γ > 0)
  const torch::Tensor dz = torch::ones({groups, 2}, torch::kDouble);
  const Outcome fused = run(y, dz, k, true, true);
  const Outcome ref = run(y, dz, k, true, false);
  expect_same(fused, ref, 1e-9, "ties");
  // Eval mode with a large negative shift: every pooled value is 0, no gradient anywhere.
  torch::nn::BatchNorm1d bn(2);
  bn->to(torch::kDouble);
  bn->eval();
  {
    torch::NoGradGuard g;
    bn->bias.fill_(-100);
  }
  torch::Tensor yy = y.clone().requires_grad_(true);
  torch::Tensor z = batch_norm_relu_max(yy, *bn, k);
  z.backward(dz);
  EXPECT_TRUE(torch::equal(z, torch::zeros({groups, 2}, torch::kDouble)));
  EXPECT_TRUE(torch::equal(yy.grad().abs(), torch::zeros({groups * k, 2}, torch::kDouble)));
  EXPECT_TRUE(torch::equal(bn->weight.grad(), torch::zeros({2}, torch::kDouble)));
}

TEST_F(BatchNormReluTest, BatchNormWithoutAffineOrRunningStatsTakesTheAtenPath) {
  set_torch_threads(2);
  torch::manual_seed(3);
  const torch::Tensor y = torch::randn({64, 6}, torch::kDouble);
  const torch::Tensor dz = torch::randn({64, 6}, torch::kDouble);
  for (auto options : {torch::nn::BatchNorm1dOptions(6).affine(false),
                       torch::nn::BatchNorm1dOptions(6).track_running_stats(false),
                       torch::nn::BatchNorm1dOptions(6).momentum(c10::nullopt)}) {
    expect_same(run(y, dz, 0, true, true, options), run(y, dz, 0, true, false, options), 1e-9,
                "options");
  }
}

// The graph of a result (and the input it saved) is released with the result: a saved output
// held outside save_for_backward would form a cycle and leak every step's activations.
TEST(BatchNormRelu, ReleasesTheGraphWithTheResult) {
  torch::nn::BatchNorm1d bn(8);
  torch::Tensor y = torch::randn({64, 8}).requires_grad_(true);
  const auto before = y.use_count();
  for (int64_t k : {0, 4}) {
    torch::Tensor z = k > 0 ? batch_norm_relu_max(y, *bn, k) : batch_norm_relu(y, *bn);
    EXPECT_GT(y.use_count(), before) << "k = " << k << ": the graph holds y";
    z = torch::Tensor();
    EXPECT_EQ(y.use_count(), before) << "k = " << k << ": the graph outlived its result";
  }
}

TEST(BatchNormRelu, RejectsShapesItCannotNormalise) {
  auto message = [](auto f) -> std::string {
    try {
      f();
    } catch (const c10::Error& e) {
      return e.what_without_backtrace();
    }
    return "<no error>";
  };
  torch::nn::BatchNorm1d bn(4);
  EXPECT_NE(message([&] { batch_norm_relu(torch::rand({8, 3}), *bn); }).find("3 channels"),
            std::string::npos);
  EXPECT_NE(message([&] { batch_norm_relu(torch::rand({8, 4, 1}), *bn); }).find("(R, C)"),
            std::string::npos);
  EXPECT_NE(message([&] { batch_norm_relu(torch::rand({1, 4}), *bn); }).find("more than one row"),
            std::string::npos);
  EXPECT_NE(message([&] { batch_norm_relu_max(torch::rand({10, 4}), *bn, 4); }).find("groups of k"),
            std::string::npos);
  EXPECT_NE(message([&] { batch_norm_relu_max(torch::rand({8, 4}), *bn, 0); }).find("k must be"),
            std::string::npos);
}

}  // namespace
}  // namespace reorient::nn
