#include "engine/nn/shared_linear.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include "engine/nn/threads.h"

namespace reorient::nn {
namespace {

// x·wᵀ and its gradients through torch::mm, the reference.
struct Result {
  torch::Tensor y, dx, dw;
};

Result run(const torch::Tensor& x0, const torch::Tensor& w0, const torch::Tensor& dy, bool ours,
           bool shared = false) {
  torch::Tensor x = x0.clone().requires_grad_(true);
  torch::Tensor w = w0.clone().requires_grad_(true);
  torch::Tensor y = !ours ? torch::mm(x, w.t()) : shared ? shared_linear(x, w) : row_parallel_linear(x, w);
  y.backward(dy);
  return {y.detach(), x.grad(), w.grad()};
}

class RowParallelLinearTest : public ::testing::Test {
 protected:
  void SetUp() override { saved_ = at::get_num_threads(); }
  void TearDown() override { at::set_num_threads(saved_); }
  int saved_ = 1;
};


TEST_F(RowParallelLinearTest, MatchesMmAndItsGradientsWithOneAndTwoThreads) {
  torch::manual_seed(0);
  // 4097 rows: an odd count, so the two row blocks differ in size; 4097·48·40 multiply-adds is
  // above the split threshold.
  const torch::Tensor x = torch::randn({4097, 48}, torch::kDouble);
  const torch::Tensor w = torch::randn({40, 48}, torch::kDouble);
  const torch::Tensor dy = torch::randn({4097, 40}, torch::kDouble);
  const Result ref = run(x, w, dy, false);
  for (int threads : {1, 2}) {
    set_torch_threads(threads);
    const Result got = run(x, w, dy, true);
    EXPECT_TRUE(torch::allclose(got.y, ref.y, 1e-12, 1e-12)) << threads;
    EXPECT_TRUE(torch::allclose(got.dx, ref.dx, 1e-12, 1e-12)) << threads;
    EXPECT_TRUE(torch::allclose(got.dw, ref.dw, 1e-12, 1e-10)) << threads;
  }
}

TEST_F(RowParallelLinearTest, SmallProblemsAndFloatInputsAgreeWithMm) {
  set_torch_threads(2);
  torch::manual_seed(1);
  // Below the threshold: a single GEMM, bit-identical to torch::mm.
  const torch::Tensor xs = torch::randn({7, 5}), ws = torch::randn({3, 5}), dys = torch::randn({7, 3});
  const Result a = run(xs, ws, dys, true), b = run(xs, ws, dys, false);
  EXPECT_TRUE(torch::equal(a.y, b.y));
  EXPECT_TRUE(torch::equal(a.dx, b.dx));
  EXPECT_TRUE(torch::equal(a.dw, b.dw));
  // float32 above it, and a non-contiguous input (a transposed view).
  const torch::Tensor xt = torch::randn({64, 3000}).t();
  const torch::Tensor w = torch::randn({32, 64}), dy = torch::randn({3000, 32});
  const Result c = run(xt, w, dy, true), d = run(xt, w, dy, false);
  EXPECT_TRUE(torch::allclose(c.y, d.y, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(c.dx, d.dx, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(c.dw, d.dw, 1e-3, 1e-3));
}

TEST_F(RowParallelLinearTest, OnlyTheRequestedGradientsAreComputed) {
  set_torch_threads(2);
  const torch::Tensor x = torch::randn({2048, 64});
  torch::Tensor w = torch::randn({64, 64}).requires_grad_(true);
  row_parallel_linear(x, w).sum().backward();
  EXPECT_FALSE(x.grad().defined());
  ASSERT_TRUE(w.grad().defined());
  EXPECT_TRUE(torch::allclose(w.grad(), x.sum(0).expand({64, 64}), 1e-3, 1e-3));
}

// float32 goes to oneDNN (a 1×1 convolution of a channels-last view): row counts divisible by 16
// (16 images), by 2 only (2 images) and odd (one image), at one and two threads, against torch::mm
// in double; and the same bits when run twice.
TEST_F(RowParallelLinearTest, SharedLinearOnOneDnnMatchesMmAndIsRepeatable) {
  torch::manual_seed(2);
  for (int64_t rows : {4096, 4098, 4097}) {
    const torch::Tensor x = torch::randn({rows, 67});
    const torch::Tensor w = torch::randn({96, 67});
    const torch::Tensor dy = torch::randn({rows, 96});
    const Result ref = run(x.to(torch::kDouble), w.to(torch::kDouble), dy.to(torch::kDouble), false);
    for (int threads : {1, 2}) {
      set_torch_threads(threads);
      const Result a = run(x, w, dy, true, true), b = run(x, w, dy, true, true);
      EXPECT_TRUE(torch::allclose(a.y.to(torch::kDouble), ref.y, 1e-4, 1e-3)) << rows << " " << threads;
      EXPECT_TRUE(torch::allclose(a.dx.to(torch::kDouble), ref.dx, 1e-4, 1e-3)) << rows << " " << threads;
      EXPECT_TRUE(torch::allclose(a.dw.to(torch::kDouble), ref.dw, 1e-4, 1e-2)) << rows << " " << threads;
      EXPECT_TRUE(torch::equal(a.y, b.y) && torch::equal(a.dx, b.dx) && torch::equal(a.dw, b.dw))
          << rows << " " << threads;
    }
  }
  // float64 takes the row-split path: within double rounding of torch::mm.
  set_torch_threads(2);
  const torch::Tensor x = torch::randn({4097, 48}, torch::kDouble);
  const torch::Tensor w = torch::randn({40, 48}, torch::kDouble);
  const torch::Tensor dy = torch::randn({4097, 40}, torch::kDouble);
  const Result got = run(x, w, dy, true, true), ref = run(x, w, dy, false);
  EXPECT_TRUE(torch::allclose(got.y, ref.y, 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(got.dw, ref.dw, 1e-12, 1e-10));
}

TEST(RowParallelLinear, RejectsMismatchedInputs) {
  auto message = [](const torch::Tensor& x, const torch::Tensor& w) -> std::string {
    try {
      row_parallel_linear(x, w);
    } catch (const c10::Error& e) {
      return e.what_without_backtrace();
    }
    return "<no error>";
  };
  EXPECT_NE(message(torch::rand({4, 3}), torch::rand({2, 5})).find("w (C_out, C_in)"),
            std::string::npos);
  EXPECT_NE(message(torch::rand({4, 3, 1}), torch::rand({2, 3})).find("x must be (R, C_in)"),
            std::string::npos);
  EXPECT_NE(message(torch::rand({4, 3}), torch::rand({2, 3}, torch::kDouble)).find("dtype"),
            std::string::npos);
  EXPECT_NE(message(torch::Tensor(), torch::rand({2, 3})).find("undefined"), std::string::npos);
  try {
    shared_linear(torch::rand({4, 3}), torch::rand({2, 5}));
    ADD_FAILURE() << "shared_linear accepted mismatched widths";
  } catch (const c10::Error& e) {
    EXPECT_NE(std::string(e.what_without_backtrace()).find("shared_linear: x must be (R, C_in)"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace reorient::nn
