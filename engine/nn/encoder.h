// The rotation-aware PointNet++ encoder φ of the paper (Section 2.1, Appendix "Encoder Training
// Details"): a coloured cloud (B, N, 6) = xyz + rgb -> an embedding (B, 128) whose Euclidean
// distances are trained (metric_loss.h) to match SO(3) geodesic angles.
//
// Architecture (EncoderConfig, preset "paper"):
//   normalise   xyz centred at the cloud centroid and scaled to the unit sphere (max norm 1);
//               rgb untouched (normalise_clouds; done inside forward unless normalise = false).
//   4 × SA      set abstraction, single-scale grouping. Per stage: FPS keeps round(ratio·N) centres
//               (ratio 0.5: 1024 -> 512 -> 256 -> 128 -> 64), ball query takes the first K = 64
//               points in index order within the radius (0.15, 0.35, 0.50, 1.0), each neighbour
//               is [xyz − centre, features] (pointnet2_ops.h), a shared MLP maps it and a max over
//               the K neighbours pools it. MLP widths with the input first: (6, 64, 64),
//               (67, 128, 128), (131, 192, 512), (515, 512, 512) -- stage 1 reads 3 relative xyz
//               + 3 rgb, later stages 3 relative xyz + the previous stage's output.
//   pool        mean over the 64 remaining points -> 512 ("max" is available).
//   head        Linear 512->256, ReLU, Linear 256->128; no activation on the embedding.
//
// Shared MLP: each layer is Linear over the channel axis (no bias) + BatchNorm + ReLU, applied to
// the (B·M·K, C) matrix of all neighbourhoods. This is exactly the reference's 1×1 Conv2d + BN2d +
// ReLU (same per-channel statistics over B, M and K) without permuting to NCHW. batch_norm = false
// gives Linear (with bias) + ReLU. BatchNorm and Siamese training: encode both clouds of every
// pair in ONE forward call (torch::cat({clouds1, clouds2})) so both sides are normalised with the
// same batch statistics, then split the embeddings; call eval() for the frozen policy encoder.
//
// FPS starts at index 0 of every cloud, so the embedding is a deterministic function of the input
// but not exactly invariant to a permutation of the points (the centres and the first-K neighbour
// choice depend on the order).
//
// Cost per cloud (shared-MLP and head multiply-accumulates, encoder_macs()):
//   paper  3,721,035,776 MACs ≈ 7.4 GFLOP forward (stage 4 alone is 58 %).
//   small  59,572,224 MACs ≈ 119 MFLOP forward, 62× cheaper; sized to train in minutes on 2 CPU
//          cores: 512 points, ratio 0.5 (-> 256, 128, 64, 32 centres), K = 32, radii (0.2, 0.4,
//          0.6, 1.0) -- larger than the paper's because the 2× sparser cloud has ≈1.4× the point
//          spacing -- MLPs (6, 16, 16), (19, 32, 32), (35, 48, 128), (131, 128, 128) (the paper's
//          widths ÷4), mean pooling, head 128->128->128 (the embedding stays 128-d, so the
//          policy's 395-d observation is unchanged). At 256 points the same network reached a
//          held-out r of only 0.89 (the tuna can at 0.84: its label, the cue to its rotation
//          about the axis, was not resolved); 512 points reached 0.90-0.94.
// The first shared-MLP layer of each stage is applied to the N points and M centres before the
// gather (the layer is linear, so this is the same function; encoder.cpp), which removes 38 % of
// the small preset's multiply-adds; encoder_macs() still counts the reference's order. In
// training the Linear layers run on oneDNN (shared_linear.h), the gather of the projected
// points minus their centre is one fused op each way (gather_minus_centre, pointnet2_ops.h) and
// BatchNorm + ReLU are fused (batch_norm_relu.h; on a stage's last layer with the max over K).
// In eval mode without grad, forward runs encoder_inference.h instead: each
// cloud on one thread, BatchNorm folded, register-tiled kernels per neighbourhood (2.1-2.6x the
// composed path for the small preset, 1.6-1.7x for the paper's). FPS and ball query are the same
// kernels on both paths (cloud_kernels.h, ISA-dispatched), so both pick the same neighbours.
// Throughput and memory, measured with `reorient bench encoder`: docs/benchmarks.md.
//
// Example:
//   EncoderConfig cfg = encoder_preset("paper");        // or config::parse<EncoderConfig>(j, path)
//   PointNet2Encoder encoder(cfg);                       // validates; throws ConfigError
//   torch::Tensor pair = torch::cat({cloud1, cloud2});   // 2 × (B, 1024, 6) -> (2B, 1024, 6)
//   torch::Tensor z = encoder->forward(pair);            // (2B, 128)
//   torch::Tensor loss = metric_loss(z.slice(0, 0, B), z.slice(0, B), geodesic_angle(q1, q2));
//   NormalisedClouds n = normalise_clouds(cloud1);       // n.centroid: the policy's (B, 3) input
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/preset.h"
#include "engine/nn/encoder_inference.h"

namespace reorient::nn {

/// Global pooling over the last stage's points.
enum class Pooling { kMean, kMax };
REORIENT_ENUM_NAMES(Pooling, {Pooling::kMean, "mean"}, {Pooling::kMax, "max"})

/// One set-abstraction stage.
struct SetAbstractionConfig {
  double ratio = 0.5;
  double radius = 0.2;
  int max_neighbours = 64;
  std::vector<int> mlp = {6, 64, 64};

  template <class V>
  void visit(V& v) {
    v("ratio", ratio, "fraction of the stage's input points kept as FPS centres",
      Rule().gt(0).le(1));
    v("radius", radius, "ball-query radius, in unit-sphere units", Rule().gt(0));
    v("max_neighbours", max_neighbours,
      "K: the first K points (index order) inside the ball; fewer are padded", Rule().ge(1));
    v("mlp", mlp,
      "shared-MLP widths, input first: 3 relative xyz + the input features (in_channels - 3 for "
      "the first stage, else the previous stage's last width)",
      Rule().min_size(2).gt(0));
  }
};

struct EncoderConfig {
  int num_points = 1024;
  int in_channels = 6;
  bool normalise = true;
  std::vector<SetAbstractionConfig> stages = {
      {0.5, 0.15, 64, {6, 64, 64}},
      {0.5, 0.35, 64, {67, 128, 128}},
      {0.5, 0.50, 64, {131, 192, 512}},
      {0.5, 1.00, 64, {515, 512, 512}},
  };
  bool batch_norm = true;
  Pooling pooling = Pooling::kMean;
  std::vector<int> head = {256, 128};
  int embedding_dim = 128;

  template <class V>
  void visit(V& v) {
    v("num_points", num_points, "points per input cloud (N)", Rule().ge(1));
    v("in_channels", in_channels, "channels per point: xyz first, then features (6 = xyz + rgb)",
      Rule().ge(3));
    v("normalise", normalise,
      "centre xyz at the centroid and scale to the unit sphere inside forward", Rule());
    v("stages", stages, "set-abstraction stages, in order", Rule().non_empty());
    v("batch_norm", batch_norm, "BatchNorm after each shared-MLP layer of the SA stages", Rule());
    v("pooling", pooling, "global pooling over the last stage's points");
    v("head", head, "head widths after the pooled descriptor; the last is the embedding",
      Rule().non_empty().gt(0));
    v("embedding_dim", embedding_dim, "embedding size D (must equal the last head width)",
      Rule().ge(1));
  }

  /// Cross-field checks (and the per-field rules, for configs built in code). Throws
  /// ConfigError naming the field, e.g. `config.encoder.stages[2].mlp[0]`.
  void validate(const std::string& path) const;
};

/// The architecture of a preset (engine/core/preset.h; see the file comment).
EncoderConfig encoder_preset(Preset preset);
/// The same by name; throws ConfigError(field, ...) listing the valid names for another one.
EncoderConfig encoder_preset(const std::string& name, const std::string& field = "preset");

/// Centres kept by a stage with `ratio` from n input points: max(1, round(ratio·n)).
std::int64_t stage_centres(double ratio, std::int64_t n);

/// Multiply-accumulates of the shared MLPs and the head for one cloud (K slots per centre are
/// always computed, padded or not). FPS, ball query, BatchNorm and ReLU are not counted.
std::int64_t encoder_macs(const EncoderConfig& config);

struct NormalisedClouds {
  torch::Tensor points;    ///< (B, N, C): xyz centred and scaled to max norm 1, rest untouched
  torch::Tensor centroid;  ///< (B, 3): the xyz mean before normalisation
};

/// Centres each cloud of points (B, N, C >= 3) at its xyz centroid and divides xyz by the largest
/// centred norm (a cloud whose points all coincide is only centred). Differentiable.
NormalisedClouds normalise_clouds(const torch::Tensor& points);

/// FPS -> ball query -> group [rel xyz, features] -> shared MLP -> max over the neighbours.
class SetAbstractionImpl : public torch::nn::Module {
 public:
  /// Throws ConfigError (fields under `path`) for a ratio, radius, K or width out of range.
  SetAbstractionImpl(const SetAbstractionConfig& config, bool batch_norm,
                     const std::string& path = "stage");

  /// xyz (B, N, 3), features (B, N, mlp[0] − 3) or undefined when mlp[0] == 3 ->
  /// {centres (B, M, 3), pooled features (B, M, mlp.back())}, M = stage_centres(ratio, N).
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& xyz,
                                                  const torch::Tensor& features);

  const SetAbstractionConfig& config() const { return config_; }
  /// [Linear, (BatchNorm1d), ReLU] per layer (read by EncoderInference).
  const torch::nn::Sequential& mlp() const { return mlp_; }

 private:
  SetAbstractionConfig config_;
  torch::nn::Sequential mlp_{nullptr};
};
TORCH_MODULE(SetAbstraction);

class PointNet2EncoderImpl : public torch::nn::Module {
 public:
  /// Validates the config first (ConfigError with fields under `path`).
  explicit PointNet2EncoderImpl(EncoderConfig config = {},
                                const std::string& path = "config.encoder");

  /// points (B, num_points, in_channels), xyz first -> embeddings (B, embedding_dim). In eval
  /// mode without grad, for float32 CPU input, through EncoderInference (encoder_inference.h);
  /// otherwise forward_composed.
  torch::Tensor forward(const torch::Tensor& points);

  /// The network composed of ATen ops and the fused kernels, differentiable, in either mode.
  torch::Tensor forward_composed(const torch::Tensor& points);

  /// false: forward always composes (the reference for tests and benchmarks). Default true.
  void set_fast_inference(bool on) { fast_inference_ = on; }

  const EncoderConfig& config() const { return config_; }
  const std::vector<SetAbstraction>& stages() const { return stages_; }
  const torch::nn::Sequential& head() const { return head_; }

 private:
  /// The inference engine for the current parameters and buffers, refolded when one of them
  /// was replaced or modified in place since the last call (tensor version counters).
  EncoderInference& inference();
  /// Throws c10::Error naming the expected (B, num_points, in_channels) for other points.
  void check_points(const torch::Tensor& points) const;

  EncoderConfig config_;
  std::vector<SetAbstraction> stages_;
  torch::nn::Sequential head_{nullptr};
  bool fast_inference_ = true;
  std::mutex inference_mutex_;
  std::unique_ptr<EncoderInference> inference_;
  std::vector<std::pair<const void*, std::uint32_t>> inference_key_;
};
TORCH_MODULE(PointNet2Encoder);

/// Embeddings (B, D) of clouds (B, N, C) without autograd (B = 0 gives (0, D)), at most `chunk`
/// clouds per forward (which bounds the composed path's memory; the inference engine streams cloud
/// by cloud anyway). The encoder's mode is the caller's: eval() for a frozen encoder.
torch::Tensor embed_clouds(PointNet2Encoder& encoder, const torch::Tensor& clouds,
                           std::int64_t chunk = 256);

}  // namespace reorient::nn
