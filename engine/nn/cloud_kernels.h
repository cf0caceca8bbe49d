// The per-cloud CPU kernels behind the PointNet++ operators (pointnet2_ops_cpu.cpp) and the
// inference engine (encoder_inference.h), on raw row-major arrays, each compiled for the
// baseline, AVX2 and AVX-512 and dispatched by active_isa() (engine/core/isa.h).
//
// Point kernels are exact: FPS and ball query compare squared distances computed as
// dx·dx + dy·dy + dz·dz in the input's precision without fused multiply-adds (their file is
// built with -ffp-contract=off), so every path returns the same indices as the scalar
// reference (tests/nn/pointnet2_ops_test.cpp pins the conventions down, pointnet2_ops.h states
// them). MLP kernels are float32 and use FMA where the path has it, so paths agree to rounding.
//
// The MLP kernels work on matrices whose row stride `ld` is a multiple of kLanes (16 floats,
// one AVX-512 register): padded columns hold zeros in the weights and the bias and so compute
// zeros, which keeps every inner loop a whole number of vectors.
#pragma once

#include <cstdint>

namespace reorient::nn::kernels {

/// Floats per vector block of the MLP kernels; strides of their matrices are multiples of it.
inline constexpr std::int64_t kLanes = 16;
inline std::int64_t padded(std::int64_t c) { return (c + kLanes - 1) / kLanes * kLanes; }

/// FPS of one cloud xyz (n, 3) from index `start`: m indices to out (pointnet2_ops.h).
void farthest_point_sample(const float* xyz, std::int64_t n, std::int64_t m, std::int64_t start,
                           std::int64_t* out);
void farthest_point_sample(const double* xyz, std::int64_t n, std::int64_t m, std::int64_t start,
                           std::int64_t* out);

/// Ball query of one centre (3) in a cloud xyz (n, 3): the first k indices in index order with
/// d² < r2 to slots[0, k), padded with the first one found; an empty ball gets its nearest point
/// in every slot. Returns how many distinct points were found (0 for an empty ball, at most k).
std::int64_t ball_query(const float* xyz, std::int64_t n, const float* centre, float r2,
                        std::int64_t k, std::int64_t* slots);
std::int64_t ball_query(const double* xyz, std::int64_t n, const double* centre, double r2,
                        std::int64_t k, std::int64_t* slots);

/// out (rows, ldw) = a (rows, cin; row stride lda) · wt (cin, ldw) + bias (ldw, or null), then
/// max(·, 0) when relu. ldw % kLanes == 0.
void linear(const float* a, std::int64_t rows, std::int64_t lda, std::int64_t cin, const float* wt,
            std::int64_t ldw, const float* bias, bool relu, float* out);

/// acc (ldw) = max(acc, max over the rows of a · wt + bias): the last shared-MLP layer and the
/// max over a neighbourhood in one pass, without writing the (rows, ldw) product.
void linear_max(const float* a, std::int64_t rows, std::int64_t lda, std::int64_t cin,
                const float* wt, std::int64_t ldw, const float* bias, float* acc);

/// out (rows, ld) = max(table[idx[r]] − q, 0) for r < rows: a neighbourhood's first-layer rows
/// from the per-point table (n, ld) and the centre's row q (ld).
void gather_sub_relu(const float* table, std::int64_t ld, const std::int64_t* idx,
                     std::int64_t rows, const float* q, float* out);

/// acc (ld) = max(acc, max over r < rows of table[idx[r]] − q).
void gather_sub_max(const float* table, std::int64_t ld, const std::int64_t* idx, std::int64_t rows,
                    const float* q, float* acc);

}  // namespace reorient::nn::kernels
