#include "engine/nn/encoder_inference.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine/nn/cloud_kernels.h"
#include "engine/nn/encoder.h"
#include "engine/nn/threads.h"

namespace reorient::nn {
namespace {

using kernels::padded;

// The folded, transposed weights of Linear (+ BatchNorm in eval mode): wt (cin, ld) and bias
// (ld) with zeros in the padded columns.
void fold(const torch::nn::LinearImpl& linear, const torch::nn::BatchNorm1dImpl* bn,
          std::int64_t& cin, std::int64_t& cout, std::int64_t& ld, std::vector<float>& wt,
          std::vector<float>& bias) {
  const torch::Tensor w = linear.weight.detach().to(torch::kDouble).contiguous();  // (cout, cin)
  cout = w.size(0);
  cin = w.size(1);
  ld = padded(cout);
  torch::Tensor scale = torch::ones({cout}, torch::kDouble);
  torch::Tensor shift = linear.bias.defined() ? linear.bias.detach().to(torch::kDouble)
                                              : torch::zeros({cout}, torch::kDouble);
  if (bn != nullptr) {
    const auto& o = bn->options;
    const torch::Tensor mean = bn->running_mean.detach().to(torch::kDouble);
    const torch::Tensor var = bn->running_var.detach().to(torch::kDouble);
    const torch::Tensor gamma =
        o.affine() ? bn->weight.detach().to(torch::kDouble) : torch::ones({cout}, torch::kDouble);
    const torch::Tensor beta =
        o.affine() ? bn->bias.detach().to(torch::kDouble) : torch::zeros({cout}, torch::kDouble);
    scale = gamma / torch::sqrt(var + o.eps());
    shift = beta + scale * (shift - mean);
  }
  const torch::Tensor folded = (w * scale.unsqueeze(1)).t().contiguous();  // (cin, cout)
  wt.assign(static_cast<std::size_t>(cin * ld), 0.0f);
  bias.assign(static_cast<std::size_t>(ld), 0.0f);
  const double* f = folded.data_ptr<double>();
  const double* t = shift.contiguous().data_ptr<double>();
  for (std::int64_t i = 0; i < cin; ++i)
    for (std::int64_t j = 0; j < cout; ++j)
      wt[static_cast<std::size_t>(i * ld + j)] = static_cast<float>(f[i * cout + j]);
  for (std::int64_t j = 0; j < cout; ++j)
    bias[static_cast<std::size_t>(j)] = static_cast<float>(t[j]);
}

template <typename T>
T* grow(std::vector<T>& v, std::int64_t n) {
  if (static_cast<std::int64_t>(v.size()) < n) v.resize(static_cast<std::size_t>(n));
  return v.data();
}

}  // namespace

bool EncoderInference::accepts(const torch::Tensor& points) {
  return points.defined() && points.device().is_cpu() && points.scalar_type() == torch::kFloat &&
         points.layout() == torch::kStrided;
}

EncoderInference::EncoderInference(const PointNet2EncoderImpl& encoder) {
  const EncoderConfig& cfg = encoder.config();
  normalise_ = cfg.normalise;
  max_pooling_ = cfg.pooling == Pooling::kMax;
  num_points_ = cfg.num_points;
  in_channels_ = cfg.in_channels;
  embedding_dim_ = cfg.embedding_dim;
  for (const SetAbstraction& sa : encoder.stages()) {
    Stage st;
    st.ratio = sa->config().ratio;
    st.r2 = static_cast<float>(sa->config().radius * sa->config().radius);  // as ball_query
    st.k = sa->config().max_neighbours;
    // The Sequential is [Linear, (BatchNorm1d), ReLU] per layer (encoder.cpp).
    const torch::nn::Sequential& mlp = sa->mlp();
    std::vector<Layer> layers;
    for (std::size_t i = 0; i < mlp->size(); ++i) {
      const auto* linear = mlp->ptr(i)->as<torch::nn::LinearImpl>();
      if (linear == nullptr) continue;
      const auto* bn =
          i + 1 < mlp->size() ? mlp->ptr(i + 1)->as<torch::nn::BatchNorm1dImpl>() : nullptr;
      Layer l;
      fold(*linear, bn, l.cin, l.cout, l.ld, l.wt, l.bias);
      layers.push_back(std::move(l));
    }
    TORCH_INTERNAL_ASSERT(!layers.empty(), "EncoderInference: a stage without layers");
    st.first = std::move(layers.front());
    st.neg_bias.resize(st.first.bias.size());
    for (std::size_t j = 0; j < st.neg_bias.size(); ++j) st.neg_bias[j] = -st.first.bias[j];
    st.rest.assign(std::make_move_iterator(layers.begin() + 1),
                   std::make_move_iterator(layers.end()));
    stages_.push_back(std::move(st));
  }
  const torch::nn::Sequential& head = encoder.head();
  for (std::size_t i = 0; i < head->size(); ++i)
    if (const auto* linear = head->ptr(i)->as<torch::nn::LinearImpl>()) {
      Layer l;
      fold(*linear, nullptr, l.cin, l.cout, l.ld, l.wt, l.bias);
      head_.push_back(std::move(l));
    }
}

torch::Tensor EncoderInference::embed(const torch::Tensor& points) {
  TORCH_CHECK(accepts(points), "EncoderInference: points must be float32 on the CPU");
  TORCH_CHECK(points.dim() == 3 && points.size(1) == num_points_ && points.size(2) == in_channels_,
              "EncoderInference: expected points (B, ", num_points_, ", ", in_channels_, "), got ",
              points.sizes());
  // Normalisation with the composed path's ATen ops, so that FPS and the ball query see
  // bit-identical coordinates and pick the same centres and neighbours.
  const torch::Tensor x = normalise_ ? normalise_clouds(points).points : points;
  const torch::Tensor xyz = x.narrow(2, 0, 3).contiguous();
  const std::int64_t fw = in_channels_ - 3;
  const torch::Tensor features = fw > 0 ? x.narrow(2, 3, fw).contiguous() : torch::Tensor();
  const std::int64_t batch = points.size(0);
  torch::Tensor out = torch::empty({batch, embedding_dim_}, points.options());
  scratch_.resize(static_cast<std::size_t>(std::max(1, at::get_num_threads())));
  const float* px = xyz.data_ptr<float>();
  const float* pf = fw > 0 ? features.data_ptr<float>() : nullptr;
  float* po = out.data_ptr<float>();
  const std::int64_t n = num_points_;
  parallel_for_dynamic(batch, [&](std::int64_t b) {
    Scratch& s = scratch_[static_cast<std::size_t>(at::get_thread_num()) % scratch_.size()];
    embed_one(px + b * n * 3, pf != nullptr ? pf + b * n * fw : nullptr, fw, s,
              po + b * embedding_dim_);
  });
  return out;
}

void EncoderInference::embed_one(const float* xyz, const float* features,
                                 std::int64_t feature_width, Scratch& s, float* out) const {
  std::int64_t n = num_points_;
  std::int64_t fw = feature_width;    // the real width of `features`
  std::int64_t f_ld = feature_width;  // its row stride
  int side = 0;                       // ping-pong between the stages' xyz / pooled buffers
  for (const Stage& st : stages_) {
    const Layer& l1 = st.first;
    const std::int64_t m = stage_centres(st.ratio, n);
    // Per-point table [xyz, features] (n, 3 + fw) and its first-layer rows (n, l1.ld).
    const std::int64_t tw = 3 + fw;
    float* table = grow(s.table, n * tw);
    for (std::int64_t j = 0; j < n; ++j) {
      std::copy(xyz + 3 * j, xyz + 3 * j + 3, table + j * tw);
      if (fw > 0) std::copy(features + j * f_ld, features + j * f_ld + fw, table + j * tw + 3);
    }
    float* per_point = grow(s.per_point, n * l1.ld);
    kernels::linear(table, n, tw, tw, l1.wt.data(), l1.ld, nullptr, false, per_point);
    // Centres by FPS from index 0, their xyz and their first-layer rows W_xyz·c − b.
    std::int64_t* centre_idx = grow(s.centre_idx, m);
    kernels::farthest_point_sample(xyz, n, m, 0, centre_idx);
    float* cxyz = grow(s.xyz[side], m * 3);
    for (std::int64_t c = 0; c < m; ++c)
      std::copy(xyz + 3 * centre_idx[c], xyz + 3 * centre_idx[c] + 3, cxyz + 3 * c);
    float* per_centre = grow(s.per_centre, m * l1.ld);
    kernels::linear(cxyz, m, 3, 3, l1.wt.data(), l1.ld, st.neg_bias.data(), false, per_centre);
    // Per neighbourhood: the distinct neighbours' rows through the later layers, max over rows.
    const Layer& last = st.rest.empty() ? l1 : st.rest.back();
    float* pooled = grow(s.pooled[side], m * last.ld);
    std::int64_t* slots = grow(s.slots, st.k);
    std::int64_t widest = l1.ld;
    for (const Layer& l : st.rest) widest = std::max(widest, l.ld);
    float* h0 = grow(s.h0, st.k * widest);
    float* h1 = grow(s.h1, st.k * widest);
    for (std::int64_t c = 0; c < m; ++c) {
      const std::int64_t found = kernels::ball_query(xyz, n, cxyz + 3 * c, st.r2, st.k, slots);
      const std::int64_t rows = std::max<std::int64_t>(found, 1);
      float* acc = pooled + c * last.ld;
      std::fill(acc, acc + last.ld, -std::numeric_limits<float>::infinity());
      const float* q = per_centre + c * l1.ld;
      if (st.rest.empty()) {
        kernels::gather_sub_max(per_point, l1.ld, slots, rows, q, acc);
      } else {
        kernels::gather_sub_relu(per_point, l1.ld, slots, rows, q, h0);
        float* in = h0;
        float* spare = h1;
        std::int64_t in_ld = l1.ld;
        for (std::size_t i = 0; i + 1 < st.rest.size(); ++i) {
          const Layer& l = st.rest[i];
          kernels::linear(in, rows, in_ld, l.cin, l.wt.data(), l.ld, l.bias.data(), true, spare);
          std::swap(in, spare);
          in_ld = l.ld;
        }
        kernels::linear_max(in, rows, in_ld, last.cin, last.wt.data(), last.ld, last.bias.data(),
                            acc);
      }
      for (std::int64_t j = 0; j < last.ld; ++j) acc[j] = std::max(acc[j], 0.0f);  // ReLU
    }
    xyz = cxyz;
    features = pooled;
    fw = last.cout;
    f_ld = last.ld;
    n = m;
    side ^= 1;
  }
  // Global pooling over the last stage's points, then the head (ReLU between its layers).
  float* g = grow(s.head[0], std::max<std::int64_t>(f_ld, 1));
  for (std::int64_t j = 0; j < fw; ++j) {
    float v = max_pooling_ ? -std::numeric_limits<float>::infinity() : 0.0f;
    for (std::int64_t i = 0; i < n; ++i)
      v = max_pooling_ ? std::max(v, features[i * f_ld + j]) : v + features[i * f_ld + j];
    g[j] = max_pooling_ ? v : v / static_cast<float>(n);
  }
  int h = 0;
  for (std::size_t i = 0; i < head_.size(); ++i) {
    const Layer& l = head_[i];
    float* next = grow(s.head[h ^ 1], l.ld);
    kernels::linear(s.head[h].data(), 1, l.cin, l.cin, l.wt.data(), l.ld, l.bias.data(),
                    i + 1 < head_.size(), next);
    h ^= 1;
  }
  std::copy(s.head[h].data(), s.head[h].data() + embedding_dim_, out);
}

}  // namespace reorient::nn
