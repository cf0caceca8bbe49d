// y = x·wᵀ for a tall matrix x, with the rows split across torch's intra-op threads.
//
// The shared MLPs of PointNet++ multiply (B·M·K, C_in) by (C_in, C_out) with C ≤ 512: tall,
// skinny GEMMs. OpenBLAS runs on ONE thread beside torch's OpenMP pool (threads.h: its own pool
// fights OpenMP for the cores), so torch::mm leaves the other cores idle for the whole GEMM share
// of a training step. Here each of torch's T threads runs the single-threaded GEMM on a block of
// rows:
//   forward   y[rows]   = x[rows]·wᵀ
//   backward  dx[rows]  = dy[rows]·w
//             dw        = Σ_t dy[rows_t]ᵀ·x[rows_t]   (one (C_out, C_in) partial per thread)
// On two cores this halves the GEMM time of a training step (docs/benchmarks.md).
//
// The row blocks depend only on the thread count, so the result is deterministic for a given
// at::get_num_threads(); dw's summation order (and so its last bits) changes with it. Below
// ~256k multiply-adds, inside a parallel region or with one thread, it is exactly torch::mm.
//
// Example:
//   torch::Tensor y = row_parallel_linear(h, linear->weight);  // (R, C_out); add a bias yourself
#pragma once

#include <torch/torch.h>

namespace reorient::nn {

/// x (R, C_in) · wᵀ with w (C_out, C_in), one floating dtype, one device -> (R, C_out).
/// Differentiable in x and w. On a GPU it is torch::mm(x, wᵀ).
torch::Tensor row_parallel_linear(const torch::Tensor& x, const torch::Tensor& w);

}  // namespace reorient::nn
