// The inference engine (encoder_inference.h) and its kernels (cloud_kernels.h) against the
// composed forward and double-precision loops, on every ISA path this CPU runs (engine/core/isa.h).
#include "engine/nn/encoder_inference.h"

#include <gtest/gtest.h>

#include <ATen/Parallel.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include "engine/nn/cloud_kernels.h"
#include "engine/nn/encoder.h"
#include "engine/core/isa.h"

namespace reorient::nn {
namespace {

struct ForcedIsa {
  explicit ForcedIsa(Isa isa) : previous(active_isa()) { force_isa(isa); }
  ~ForcedIsa() { force_isa(previous); }
  Isa previous;
};

std::vector<float> uniform(std::size_t n, std::mt19937& g) {
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<float> v(n);
  for (float& x : v) x = u(g);
  return v;
}

TEST(Isa, NamesParseAndTheDetectedPathIsAvailable) {
  for (Isa isa : {Isa::kBaseline, Isa::kAvx2, Isa::kAvx512})
    EXPECT_EQ(parse_isa(isa_name(isa)), isa);
  try {
    parse_isa("sse9");
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'sse9'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("baseline, avx2, avx512"), std::string::npos);
  }
  const std::vector<Isa> paths = available_isas();
  ASSERT_FALSE(paths.empty());
  EXPECT_EQ(paths.front(), Isa::kBaseline);
  EXPECT_EQ(paths.back(), detected_isa());
}

// linear / linear_max / gather kernels against double loops, for widths that are and are not
// multiples of the vector blocks and row counts that leave every tile remainder.
TEST(CloudKernels, MlpKernelsMatchDoubleLoopsOnEveryIsaPath) {
  std::mt19937 g(7);
  for (Isa isa : available_isas()) {
    SCOPED_TRACE(isa_name(isa));
    ForcedIsa forced(isa);
    for (const auto [rows, cin, cout] : std::vector<std::array<std::int64_t, 3>>{
             {1, 3, 16}, {7, 19, 32}, {13, 35, 48}, {37, 131, 128}, {64, 64, 20}, {5, 512, 512}}) {
      SCOPED_TRACE(std::to_string(rows) + "x" + std::to_string(cin) + "->" + std::to_string(cout));
      const std::int64_t ld = kernels::padded(cout), lda = cin + 1;  // a row stride != cin
      const std::vector<float> a = uniform(static_cast<std::size_t>(rows * lda), g);
      std::vector<float> wt(static_cast<std::size_t>(cin * ld), 0.0f), bias(ld, 0.0f);
      for (std::int64_t k = 0; k < cin; ++k)
        for (std::int64_t c = 0; c < cout; ++c) wt[k * ld + c] = uniform(1, g)[0];
      for (std::int64_t c = 0; c < cout; ++c) bias[c] = uniform(1, g)[0];
      std::vector<float> out(static_cast<std::size_t>(rows * ld), 7.0f);
      std::vector<float> acc(ld, -std::numeric_limits<float>::infinity());
      kernels::linear(a.data(), rows, lda, cin, wt.data(), ld, bias.data(), true, out.data());
      kernels::linear_max(a.data(), rows, lda, cin, wt.data(), ld, bias.data(), acc.data());
      const double tol = 2e-6 * cin;
      for (std::int64_t c = 0; c < ld; ++c) {
        double best = -std::numeric_limits<double>::infinity();
        for (std::int64_t r = 0; r < rows; ++r) {
          double s = bias[c];
          for (std::int64_t k = 0; k < cin; ++k) s += double(a[r * lda + k]) * wt[k * ld + c];
          best = std::max(best, s);
          ASSERT_NEAR(out[r * ld + c], std::max(s, 0.0), tol) << "row " << r << " col " << c;
        }
        ASSERT_NEAR(acc[c], best, tol) << "col " << c;
        if (c >= cout) {
          EXPECT_EQ(acc[c], 0.0f) << "padded columns compute zeros";
        }
      }
      // Gathers: rows of a table minus a centre row.
      const std::vector<float> table = uniform(static_cast<std::size_t>(50 * ld), g);
      const std::vector<float> q = uniform(static_cast<std::size_t>(ld), g);
      std::vector<std::int64_t> idx(static_cast<std::size_t>(rows));
      for (std::int64_t r = 0; r < rows; ++r) idx[r] = (r * 17 + 3) % 50;
      std::vector<float> h(static_cast<std::size_t>(rows * ld));
      std::vector<float> m(ld, -std::numeric_limits<float>::infinity());
      kernels::gather_sub_relu(table.data(), ld, idx.data(), rows, q.data(), h.data());
      kernels::gather_sub_max(table.data(), ld, idx.data(), rows, q.data(), m.data());
      for (std::int64_t c = 0; c < ld; ++c) {
        float best = -std::numeric_limits<float>::infinity();
        for (std::int64_t r = 0; r < rows; ++r) {
          const float d = table[idx[r] * ld + c] - q[c];
          best = std::max(best, d);
          ASSERT_EQ(h[r * ld + c], std::max(d, 0.0f));
        }
        ASSERT_EQ(m[c], best);
      }
    }
  }
}

torch::Tensor random_clouds(int64_t b, int64_t n) {
  return torch::cat({torch::randn({b, n, 3}) * 0.1 + 0.5, torch::rand({b, n, 3})}, 2);
}

// An encoder with non-trivial BatchNorm statistics and affine parameters, in eval mode.
PointNet2Encoder trained_looking(const EncoderConfig& cfg, int64_t seed) {
  torch::manual_seed(seed);
  PointNet2Encoder enc(cfg);
  {
    torch::NoGradGuard no_grad;
    for (auto& p : enc->named_parameters())
      if (p.key().find("mlp") != std::string::npos && p.value().dim() == 1)
        p.value().uniform_(0.5, 1.5);  // BatchNorm γ (β gets the same range: non-zero)
    enc->train();
    for (int i = 0; i < 3; ++i) enc->forward(random_clouds(8, cfg.num_points));
  }
  enc->eval();
  return enc;
}

double max_rel_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).abs().max() / b.abs().max().clamp_min(1e-12)).item<double>();
}

// Configs that exercise every branch: the presets, a stage with one layer (gather + max), a
// stage with three layers, widths that are not multiples of 16, no BatchNorm, max pooling.
std::vector<std::pair<std::string, EncoderConfig>> configs() {
  EncoderConfig odd;
  odd.num_points = 100;
  odd.stages = {{0.5, 0.3, 8, {6, 20}}, {0.4, 0.6, 12, {23, 24, 40, 36}}, {0.5, 1.5, 5, {39, 50}}};
  odd.head = {30, 17};
  odd.embedding_dim = 17;
  odd.pooling = Pooling::kMax;
  EncoderConfig no_bn = odd;
  no_bn.batch_norm = false;
  no_bn.pooling = Pooling::kMean;
  EncoderConfig paper = encoder_preset("paper");
  return {{"small", encoder_preset("small")},
          {"odd", odd},
          {"odd without BatchNorm", no_bn},
          {"paper", paper}};
}

TEST(EncoderInference, EqualsTheComposedForwardOnEveryIsaPath) {
  for (const auto& [name, cfg] : configs()) {
    SCOPED_TRACE(name);
    PointNet2Encoder enc = trained_looking(cfg, 3);
    torch::manual_seed(11);
    const int64_t b = name == "paper" ? 3 : 9;
    const torch::Tensor x = random_clouds(b, cfg.num_points);
    torch::NoGradGuard no_grad;
    const torch::Tensor ref = enc->forward_composed(x);
    for (Isa isa : available_isas()) {
      SCOPED_TRACE(isa_name(isa));
      ForcedIsa forced(isa);
      const torch::Tensor z = enc->forward(x);  // eval, no grad, float32: the engine
      ASSERT_EQ(z.sizes(), ref.sizes());
      EXPECT_LT(max_rel_diff(z, ref), 2e-5);
      EXPECT_LT(max_rel_diff(EncoderInference(*enc).embed(x), ref), 2e-5);
    }
  }
}

TEST(EncoderInference, SameBitsAtAnyThreadCount) {
  PointNet2Encoder enc = trained_looking(encoder_preset("small"), 5);
  const torch::Tensor x = random_clouds(7, 512);
  torch::NoGradGuard no_grad;
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const torch::Tensor one = enc->forward(x);
  at::set_num_threads(3);
  const torch::Tensor three = enc->forward(x);
  at::set_num_threads(threads);
  EXPECT_TRUE(torch::equal(one, three));
  // Each cloud is its own computation: a batch's rows are the clouds' own embeddings.
  EXPECT_TRUE(torch::equal(one.slice(0, 2, 3), enc->forward(x.slice(0, 2, 3))));
}

TEST(EncoderInference, RefoldsWhenAParameterOrBufferChanges) {
  PointNet2Encoder enc = trained_looking(encoder_preset("small"), 6);
  const torch::Tensor x = random_clouds(4, 512);
  torch::NoGradGuard no_grad;
  const torch::Tensor before = enc->forward(x);
  enc->named_parameters()["head.0.weight"].mul_(1.5);  // in place, as an optimiser step
  const torch::Tensor after = enc->forward(x);
  EXPECT_GT((after - before).abs().max().item<double>(), 1e-3);
  EXPECT_LT(max_rel_diff(after, enc->forward_composed(x)), 2e-5);
  enc->named_buffers()["sa2.mlp.1.running_mean"].add_(0.3);
  EXPECT_LT(max_rel_diff(enc->forward(x), enc->forward_composed(x)), 2e-5);
}

TEST(EncoderInference, TrainingModeGradAndOtherDtypesTakeTheComposedPath) {
  PointNet2Encoder enc = trained_looking(encoder_preset("small"), 8);
  const torch::Tensor x = random_clouds(2, 512);
  EXPECT_TRUE(enc->forward(x).requires_grad());  // eval mode with grad: composed, differentiable
  torch::NoGradGuard no_grad;
  enc->to(torch::kDouble);
  const torch::Tensor xd = x.to(torch::kDouble);
  EXPECT_FALSE(EncoderInference::accepts(xd));
  EXPECT_EQ(enc->forward(xd).scalar_type(), torch::kDouble);
  enc->set_fast_inference(false);  // the switch the benchmarks use for the composed baseline
  enc->to(torch::kFloat);
  EXPECT_TRUE(torch::equal(enc->forward(x), enc->forward_composed(x)));
  try {
    EncoderInference(*enc).embed(random_clouds(2, 256));
    FAIL() << "no error";
  } catch (const c10::Error& e) {
    EXPECT_NE(std::string(e.what()).find("expected points (B, 512, 6)"), std::string::npos);
  }
}

}  // namespace
}  // namespace reorient::nn
