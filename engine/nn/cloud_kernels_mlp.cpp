// The float32 MLP kernels of cloud_kernels.h: register-tiled products for the small, tall
// matrices of a PointNet++ neighbourhood (K rows by at most a few hundred channels). Each path
// (isa_variants.h) uses its native vector V of L floats (16 for AVX-512, 8 for AVX2, 4 for the
// baseline) and its own tile: RB rows by NV vectors, sized so that the RB·NV accumulators, one
// row of NV weight vectors and a broadcast fit the register file (32 zmm; 16 ymm; 16 xmm).
#include "engine/nn/cloud_kernels.h"
#include "engine/core/isa_variants.h"

namespace reorient::nn::kernels {
namespace {

using simd::vload;
using simd::vstore;

template <typename V>
[[gnu::always_inline]] inline V vmax(const V& a, const V& b) {
  return a > b ? a : b;
}
template <typename V>
[[gnu::always_inline]] inline V relu(const V& a) {
  const V zero = {};
  return a > zero ? a : zero;
}

// acc[r][v] = bias[v] + Σ_k a[r][k] · w[k][v] for RB rows and NV column vectors; w and bias
// already point at the column block.
template <typename V, int L, int RB, int NV>
[[gnu::always_inline]] inline void tile(const float* a, std::int64_t lda, std::int64_t cin,
                                        const float* w, std::int64_t ldw, const float* bias,
                                        V (&acc)[RB][NV]) {
  for (int v = 0; v < NV; ++v) {
    const V b = bias != nullptr ? vload<V>(bias + L * v) : V{};
    for (int r = 0; r < RB; ++r) acc[r][v] = b;
  }
  for (std::int64_t k = 0; k < cin; ++k) {
    const float* wk = w + k * ldw;
    V wv[NV];
    for (int v = 0; v < NV; ++v) wv[v] = vload<V>(wk + L * v);
    for (int r = 0; r < RB; ++r) {
      const float s = a[r * lda + k];
      for (int v = 0; v < NV; ++v) acc[r][v] += wv[v] * s;
    }
  }
}

// All rows of one column block, RB at a time, the remainder with halved tiles. kMax: fold the
// rows into out[0, NV·L) with max; else write them (rectified when use_relu) to out (n, ldw).
template <typename V, int L, int NV, int RB, bool kMax>
[[gnu::always_inline]] inline void rows(const float* a, std::int64_t r0, std::int64_t n,
                                        std::int64_t lda, std::int64_t cin, const float* w,
                                        std::int64_t ldw, const float* bias, bool use_relu,
                                        float* out) {
  std::int64_t r = r0;
  for (; r + RB <= n; r += RB) {
    V acc[RB][NV];
    tile<V, L, RB, NV>(a + r * lda, lda, cin, w, ldw, bias, acc);
    if constexpr (kMax) {
      for (int v = 0; v < NV; ++v) {
        V m = acc[0][v];
        for (int i = 1; i < RB; ++i) m = vmax(m, acc[i][v]);
        vstore(out + L * v, vmax(vload<V>(out + L * v), m));
      }
    } else {
      for (int i = 0; i < RB; ++i)
        for (int v = 0; v < NV; ++v)
          vstore(out + (r + i) * ldw + L * v, use_relu ? relu(acc[i][v]) : acc[i][v]);
    }
  }
  if constexpr (RB > 1)
    rows<V, L, NV, RB / 2, kMax>(a, r, n, lda, cin, w, ldw, bias, use_relu, out);
}

// Row tiles of the three column-block widths (1, 2, 4 vectors) per path.
template <int W>
struct Tiles;
template <>
struct Tiles<16> {
  static constexpr int kRb1 = 8, kRb2 = 4, kRb4 = 2;
};
template <>
struct Tiles<32> {
  static constexpr int kRb1 = 8, kRb2 = 4, kRb4 = 2;
};
template <>
struct Tiles<64> {
  static constexpr int kRb1 = 8, kRb2 = 6, kRb4 = 4;
};

// The column blocks: 4, 2 or 1 vectors per block, the widest that divides ldw.
template <int W, bool kMax>
[[gnu::always_inline]] inline void product(const float* a, std::int64_t n, std::int64_t lda,
                                           std::int64_t cin, const float* wt, std::int64_t ldw,
                                           const float* bias, bool use_relu, float* out) {
  using V = typename simd::Vec<float, W>::type;
  constexpr int L = simd::Vec<float, W>::kLanes;
  using T = Tiles<W>;
  const std::int64_t vectors = ldw / L;
  const int nv = vectors % 4 == 0 ? 4 : vectors % 2 == 0 ? 2 : 1;
  for (std::int64_t c = 0; c < ldw; c += nv * L) {
    const float* b = bias != nullptr ? bias + c : nullptr;
    float* o = out + c;
    if (nv == 4) rows<V, L, 4, T::kRb4, kMax>(a, 0, n, lda, cin, wt + c, ldw, b, use_relu, o);
    else if (nv == 2) rows<V, L, 2, T::kRb2, kMax>(a, 0, n, lda, cin, wt + c, ldw, b, use_relu, o);
    else rows<V, L, 1, T::kRb1, kMax>(a, 0, n, lda, cin, wt + c, ldw, b, use_relu, o);
  }
}

template <int W>
[[gnu::always_inline]] inline void linear_body(const float* a, std::int64_t n, std::int64_t lda,
                                               std::int64_t cin, const float* wt, std::int64_t ldw,
                                               const float* bias, bool use_relu, float* out) {
  product<W, false>(a, n, lda, cin, wt, ldw, bias, use_relu, out);
}

template <int W>
[[gnu::always_inline]] inline void linear_max_body(const float* a, std::int64_t n, std::int64_t lda,
                                                   std::int64_t cin, const float* wt,
                                                   std::int64_t ldw, const float* bias,
                                                   float* acc) {
  product<W, true>(a, n, lda, cin, wt, ldw, bias, false, acc);
}

template <int W>
[[gnu::always_inline]] inline void gather_sub_relu_body(const float* table, std::int64_t ld,
                                                        const std::int64_t* idx, std::int64_t n,
                                                        const float* q, float* out) {
  using V = typename simd::Vec<float, W>::type;
  constexpr int L = simd::Vec<float, W>::kLanes;
  for (std::int64_t r = 0; r < n; ++r) {
    const float* row = table + idx[r] * ld;
    float* o = out + r * ld;
    for (std::int64_t c = 0; c < ld; c += L)
      vstore(o + c, relu(vload<V>(row + c) - vload<V>(q + c)));
  }
}

template <int W>
[[gnu::always_inline]] inline void gather_sub_max_body(const float* table, std::int64_t ld,
                                                       const std::int64_t* idx, std::int64_t n,
                                                       const float* q, float* acc) {
  using V = typename simd::Vec<float, W>::type;
  constexpr int L = simd::Vec<float, W>::kLanes;
  for (std::int64_t r = 0; r < n; ++r) {
    const float* row = table + idx[r] * ld;
    for (std::int64_t c = 0; c < ld; c += L)
      vstore(acc + c, vmax(vload<V>(acc + c), vload<V>(row + c) - vload<V>(q + c)));
  }
}

REORIENT_ISA_VARIANTS(void, linear_k,
                      (const float* a, std::int64_t n, std::int64_t lda, std::int64_t cin,
                       const float* wt, std::int64_t ldw, const float* bias, bool use_relu,
                       float* out),
                      (a, n, lda, cin, wt, ldw, bias, use_relu, out), linear_body<W>)
REORIENT_ISA_VARIANTS(void, linear_max_k,
                      (const float* a, std::int64_t n, std::int64_t lda, std::int64_t cin,
                       const float* wt, std::int64_t ldw, const float* bias, float* acc),
                      (a, n, lda, cin, wt, ldw, bias, acc), linear_max_body<W>)
REORIENT_ISA_VARIANTS(void, gather_sub_relu_k,
                      (const float* table, std::int64_t ld, const std::int64_t* idx, std::int64_t n,
                       const float* q, float* out),
                      (table, ld, idx, n, q, out), gather_sub_relu_body<W>)
REORIENT_ISA_VARIANTS(void, gather_sub_max_k,
                      (const float* table, std::int64_t ld, const std::int64_t* idx, std::int64_t n,
                       const float* q, float* acc),
                      (table, ld, idx, n, q, acc), gather_sub_max_body<W>)

}  // namespace

void linear(const float* a, std::int64_t rows, std::int64_t lda, std::int64_t cin, const float* wt,
            std::int64_t ldw, const float* bias, bool relu, float* out) {
  REORIENT_ISA_CALL(linear_k, (a, rows, lda, cin, wt, ldw, bias, relu, out));
}

void linear_max(const float* a, std::int64_t rows, std::int64_t lda, std::int64_t cin,
                const float* wt, std::int64_t ldw, const float* bias, float* acc) {
  REORIENT_ISA_CALL(linear_max_k, (a, rows, lda, cin, wt, ldw, bias, acc));
}

void gather_sub_relu(const float* table, std::int64_t ld, const std::int64_t* idx,
                     std::int64_t rows, const float* q, float* out) {
  REORIENT_ISA_CALL(gather_sub_relu_k, (table, ld, idx, rows, q, out));
}

void gather_sub_max(const float* table, std::int64_t ld, const std::int64_t* idx, std::int64_t rows,
                    const float* q, float* acc) {
  REORIENT_ISA_CALL(gather_sub_max_k, (table, ld, idx, rows, q, acc));
}

}  // namespace reorient::nn::kernels
