// PointNet++ set-abstraction primitives on batched tensors: farthest point sampling (FPS), ball
// query and grouping with relative coordinates.
//
// Conventions (they follow the reference implementation, PointNet++ by Qi et al., and its
// PyTorch ports):
//  * Shapes: xyz (B, N, 3) float32 or float64; indices int64 on the device of the input.
//  * FPS uses squared Euclidean distances. The running distance to the selected set starts at
//    +infinity; the next point is the argmax of it, ties going to the LOWEST index. The first
//    point is index 0 of every cloud (deterministic, as the official code) unless
//    FpsOptions::random_start asks for a uniform random start per cloud.
//  * Ball query keeps the first K points IN INDEX ORDER whose squared distance to the centre is
//    strictly below radius² (d² < r², r² rounded to the input dtype) -- not the K nearest. When
//    fewer than K are inside, the remaining slots repeat the first index found. A centre taken
//    from the same cloud (as FPS centres are) is always inside its own ball, so every row holds at
//    least the centre. A centre with no point inside (only possible for a foreign centre) gets
//    all K slots set to its nearest point, so the output is always a valid index.
//  * Grouping returns (B, M, K, 3 + C) with the RELATIVE xyz (neighbour − centre) FIRST, then the
//    C point features, as the single-scale-grouping reference does. So the first shared-MLP layer
//    of a stage reads 3 + C channels: the paper's (6, 64, 64) for stage 1 is 3 rel-xyz + 3 rgb, and
//    (67, ...), (131, ...), (515, ...) are 3 + the previous stage's output width.
//  * Gradients: FPS and ball query return indices (no gradient). The gather/group functions are
//    built from index_select, so autograd flows into the features and into xyz (through the
//    relative coordinates); the backward pass is the matching index_add (a scatter-add).
//
// Devices: the CPU kernels (pointnet2_ops_cpu.cpp) work on raw accessors and split the work with
// at::parallel_for: FPS over the clouds of the batch, ball query over the (cloud, centre) rows;
// problems below ~65k distance evaluations per task run inline. A CUDA tensor is rejected with a clear error unless
// reorient is built with REORIENT_WITH_CUDA against a CUDA libtorch (see pointnet2_kernels.h).
//
// Example:
//   torch::Tensor xyz = torch::rand({8, 1024, 3});                  // (B, N, 3)
//   torch::Tensor rgb = torch::rand({8, 1024, 3});                  // (B, N, C)
//   torch::Tensor centre_idx = farthest_point_sample(xyz, 512);     // (8, 512) int64
//   torch::Tensor centres = gather_points(xyz, centre_idx);         // (8, 512, 3)
//   torch::Tensor nbr = ball_query(xyz, centres, 0.15, 64);         // (8, 512, 64) int64
//   torch::Tensor g = group_relative(xyz, centres, rgb, nbr);       // (8, 512, 64, 6)
#pragma once

#include <torch/torch.h>

#include <cstdint>

namespace reorient::nn {

struct FpsOptions {
  /// false: every cloud starts at index 0. true: each cloud starts at an index drawn uniformly
  /// from [0, N) with `generator` (the default CPU generator when it is empty).
  bool random_start = false;
  c10::optional<at::Generator> generator;

  /// Random start from a fresh CPU generator seeded with `seed` (reproducible).
  static FpsOptions random(std::uint64_t seed);
};

/// Indices (B, m) int64 of m farthest points of each cloud xyz (B, N, 3); 1 <= m <= N. The first
/// column is the start index. No gradient.
torch::Tensor farthest_point_sample(const torch::Tensor& xyz, std::int64_t m,
                                    const FpsOptions& options = {});

/// Indices (B, M, k) int64: for each centre (B, M, 3) the first k points of xyz (B, N, 3) in
/// index order with d² < radius², padded with the first one found (see the file comment).
/// radius > 0, k >= 1. No gradient.
torch::Tensor ball_query(const torch::Tensor& xyz, const torch::Tensor& centres, double radius,
                         std::int64_t k);

/// values (B, N, C) gathered at idx (B, ...) int64 -> (B, ..., C). Differentiable in `values`.
torch::Tensor gather_points(const torch::Tensor& values, const torch::Tensor& idx);

/// values[idx] − shift, row by row: values (B, N, C) gathered at idx (B, M, K) int64, minus
/// shift (B, M, C) of each row's centre -> (B, M, K, C). Differentiable in values and shift. On
/// the CPU one pass each way (the composed gather − broadcast subtraction writes the gather,
/// then the difference, and its backward a negated copy of the whole gradient before reducing
/// it over K); the backward scatter-adds into values cloud by cloud and channel block by channel
/// block, in a fixed order, so it is deterministic at any thread count.
torch::Tensor gather_minus_centre(const torch::Tensor& values, const torch::Tensor& shift,
                                  const torch::Tensor& idx);

/// Grouped neighbourhoods (B, M, K, 3 + C): [xyz[idx] − centre, features[idx]] along the last
/// axis. `features` (B, N, C) may be undefined, giving (B, M, K, 3). idx is a ball_query result
/// (B, M, K). Differentiable in xyz, centres and features.
torch::Tensor group_relative(const torch::Tensor& xyz, const torch::Tensor& centres,
                             const torch::Tensor& features, const torch::Tensor& idx);

}  // namespace reorient::nn
