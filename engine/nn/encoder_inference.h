// The encoder's inference path on the CPU: what a frozen encoder computes for the policies
// (once per env and policy step), without autograd, ATen dispatch or temporaries.
//
// A PointNet2Encoder in eval mode is a fixed function of its cloud, and every cloud of a batch
// is independent, so EncoderInference runs each cloud start to finish on one of torch's threads
// with its working set in that core's cache: FPS and ball query (cloud_kernels.h, the same
// exact kernels as the training path, so the same centres and neighbours), the first layer on the
// points and centres, then per neighbourhood the later layers and the max over its rows in
// register tiles, the pooling and the head. BatchNorm uses its running statistics (eval mode) and
// is folded into the weights at construction: s = γ / sqrt(var + ε), W' = s·W, b' = β − s·μ.
// Ball-query padding repeats a neighbour, which cannot change a max, so only the distinct
// neighbours are multiplied. Buffers are per thread and reused across calls.
//
// Results equal the composed forward (PointNet2EncoderImpl::forward_composed) to float rounding
// (tests/nn/encoder_inference_test.cpp), are the same at any thread count (a cloud's arithmetic
// does not depend on the split), and differ between the ISA paths of isa.h only by rounding.
// PointNet2EncoderImpl::forward takes this path by itself in eval mode without grad for float32
// CPU input, refolding when a parameter or buffer changed (their version counters).
//
// Example:
//   encoder->eval();
//   torch::NoGradGuard no_grad;
//   torch::Tensor z = encoder->forward(clouds);            // (B, 128), through this engine
//   nn::EncoderInference engine(*encoder);                 // or explicitly
//   torch::Tensor z2 = engine.embed(clouds);
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

namespace reorient::nn {

class PointNet2EncoderImpl;

class EncoderInference {
 public:
  /// Folds the encoder's weights now (later changes to the encoder are not seen).
  explicit EncoderInference(const PointNet2EncoderImpl& encoder);

  /// points (B, num_points, in_channels) float32 on the CPU -> embeddings (B, embedding_dim).
  torch::Tensor embed(const torch::Tensor& points);

  /// Whether embed() accepts these points (float32, CPU); else use the composed forward.
  static bool accepts(const torch::Tensor& points);

 private:
  struct Layer {
    std::int64_t cin = 0, cout = 0, ld = 0;  // ld: cout padded to kernels::kLanes
    std::vector<float> wt;                   // (cin, ld), the folded weights transposed
    std::vector<float> bias;                 // (ld)
  };
  struct Stage {
    double ratio = 0;
    float r2 = 0;
    std::int64_t k = 0;
    Layer first;  // rows 0..2 read the relative xyz; its bias enters through the centres
    std::vector<float> neg_bias;  // −bias of the first layer, added to the centres' rows
    std::vector<Layer> rest;
  };
  struct Scratch {
    std::vector<float> table, per_point, per_centre, h0, h1, xyz[2], pooled[2], head[2];
    std::vector<std::int64_t> centre_idx, slots;
  };

  void embed_one(const float* xyz, const float* features, std::int64_t feature_width, Scratch& s,
                 float* out) const;

  bool normalise_ = true;
  bool max_pooling_ = false;
  std::int64_t num_points_ = 0, in_channels_ = 0, embedding_dim_ = 0;
  std::vector<Stage> stages_;
  std::vector<Layer> head_;
  std::vector<Scratch> scratch_;  // one per torch thread
};

}  // namespace reorient::nn
