// y = x·wᵀ for the tall row matrices of PointNet++'s shared MLPs, on the fastest GEMM this
// build of libtorch has for each dtype.
//
// A shared-MLP layer multiplies (B·M·K, C_in) by (C_in, C_out) with C ≤ 512: tall, skinny GEMMs,
// about 60 % of a training step. Two engines sit behind one function:
//   float32   a 1×1 convolution on a channels-last view of the rows, which ATen runs on oneDNN
//             (its JIT kernels for the CPU it finds: AVX-512 where present, AVX2 otherwise) for
//             the forward and both products of the backward. The (R, C) row-major matrix IS the
//             channels-last layout of an (n, C, R/n, 1) image batch, so nothing is copied; n = 16
//             (the largest power of two ≤ 16 dividing R) keeps ATen on oneDNN at one thread too.
//             On this machine oneDNN reaches ~350 GFLOP/s against OpenBLAS's ~200 (whose
//             Haswell kernels OPENBLAS_CORETYPE pins): training the paper preset at batch 4 went
//             from 10.2 to 15.1 clouds/s (docs/benchmarks.md).
//   float64   (the reference tests) and small products: OpenBLAS, on one thread beside torch's
//             pool (threads.h), with the rows split over torch's threads:
//               forward   y[rows]  = x[rows]·wᵀ
//               backward  dx[rows] = dy[rows]·w,   dw = Σ_t dy[rows_t]ᵀ·x[rows_t]
//             The row blocks depend only on the thread count; below ~256k multiply-adds, inside a
//             parallel region or with one thread, it is exactly torch::mm.
// Both are deterministic for a given at::get_num_threads() (dw's summation order, and so its last
// bits, changes with it).
//
// Example:
//   torch::Tensor y = shared_linear(h, linear->weight);  // (R, C_out); add a bias yourself
#pragma once

#include <torch/torch.h>

namespace reorient::nn {

/// x (R, C_in) · wᵀ with w (C_out, C_in), one floating dtype, one device -> (R, C_out).
/// Differentiable in x and w. On a GPU it is torch::mm(x, wᵀ).
torch::Tensor shared_linear(const torch::Tensor& x, const torch::Tensor& w);

/// The OpenBLAS row-split path alone, whatever the dtype (the tests compare both paths).
torch::Tensor row_parallel_linear(const torch::Tensor& x, const torch::Tensor& w);

}  // namespace reorient::nn
