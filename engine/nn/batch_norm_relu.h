// BatchNorm + ReLU (+ the max over each neighbourhood) of the shared MLPs, fused into row-major
// CPU kernels.
//
// A PointNet++ shared-MLP layer is Linear -> BatchNorm -> ReLU on a (B·M·K, C) matrix, and the
// stage ends with a max over the K rows of each neighbourhood. Composed from ATen ops that is
// BatchNorm forward (two passes), ReLU, max over K; backward max (zeros + scatter), ReLU
// (threshold_backward), BatchNorm (two passes). ATen's BatchNorm kernels walk a 2-D input one
// channel at a time with a stride of C, which is fast while the matrix fits in the cache and
// slow beyond it (8x slower per row once the matrix leaves the cache, docs/benchmarks.md).
// Here every pass streams the rows in order, split
// over torch's threads, with per-thread partial sums in double:
//   batch_norm_relu      forward: statistics, then relu(γ·x̂ + β); backward: one reduction pass
//                        over (y, dz), one pass writing dy. ReLU's mask is recomputed from y.
//   batch_norm_relu_max  the last layer of a stage: the normalised, rectified rows are reduced
//                        to their max over each group of k consecutive rows as they are made,
//                        so the (R, C) activation is never written; the backward reads y once
//                        and writes dy once (the pooled gradient reaches one row per group and
//                        channel, the batch statistics' terms reach every row).
// The arithmetic is BatchNorm1d's: training mode normalises with the batch mean and biased
// variance and updates running_mean / running_var (unbiased, momentum or the cumulative
// average) and num_batches_tracked as BatchNorm1d::forward does; eval mode uses the running
// statistics. The result matches torch::relu(bn->forward(y)) (and its max over k) to float
// rounding, and so do the gradients of y, γ and β (tests/nn/batch_norm_relu_test.cpp).
//
// Ties in the max go to the first row of the group (as at::max over a dimension); ties are
// padding copies of one neighbour, whose gradients the gather's backward sums, or channels
// where every row is rectified to zero, which get no gradient.
//
// A BatchNorm1d without affine parameters or running statistics, a non-CPU tensor or
// a non-floating dtype takes the composed ATen path.
//
// Example:
//   torch::Tensor h = batch_norm_relu(shared_linear(x, w1), *bn1);                 // (R, C1)
//   torch::Tensor pooled = batch_norm_relu_max(shared_linear(h, w2), *bn2, k);     // (R/k, C2)
#pragma once

#include <torch/torch.h>

#include <cstdint>

namespace reorient::nn {

/// relu(bn(y)) for y (R, C) and a BatchNorm1d over C channels, in bn's mode (training or eval).
torch::Tensor batch_norm_relu(const torch::Tensor& y, torch::nn::BatchNorm1dImpl& bn);

/// The max over each group of k consecutive rows of relu(bn(y)): y (G·k, C) -> (G, C).
torch::Tensor batch_norm_relu_max(const torch::Tensor& y, torch::nn::BatchNorm1dImpl& bn,
                                  std::int64_t k);

}  // namespace reorient::nn
