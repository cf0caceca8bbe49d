// FPS and ball query of one cloud (cloud_kernels.h). Built with -ffp-contract=off (CMakeLists):
// the squared distances must round as the scalar reference's, on every path, for the indices to
// be the same.
#include <algorithm>
#include <cstring>
#include <limits>
#include <vector>

#include "engine/nn/cloud_kernels.h"
#include "engine/core/isa_variants.h"

namespace reorient::nn::kernels {
namespace {

using simd::vload;
using simd::vstore;

// FPS on a structure-of-arrays copy: one pass per pick updates the running distance to the
// selected set and its maximum a vector at a time; a second, short scan finds the first index
// holding that maximum (the reference's tie rule: the lowest index wins).
template <typename T, int W>
[[gnu::always_inline]] inline void fps_body(const T* xyz, std::int64_t n, std::int64_t m,
                                            std::int64_t start, std::int64_t* out) {
  using V = typename simd::Vec<T, W>::type;
  constexpr std::int64_t L = simd::Vec<T, W>::kLanes;
  thread_local std::vector<T> scratch;
  const std::int64_t np = (n + L - 1) / L * L;
  scratch.resize(static_cast<std::size_t>(4 * np));
  T* x = scratch.data();
  T* y = x + np;
  T* z = y + np;
  T* md = z + np;
  for (std::int64_t j = 0; j < n; ++j) {
    x[j] = xyz[3 * j];
    y[j] = xyz[3 * j + 1];
    z[j] = xyz[3 * j + 2];
    md[j] = std::numeric_limits<T>::infinity();
  }
  for (std::int64_t j = n; j < np; ++j) {  // padding: never the maximum
    x[j] = y[j] = z[j] = 0;
    md[j] = -std::numeric_limits<T>::infinity();
  }
  std::int64_t current = start;
  for (std::int64_t i = 0; i < m; ++i) {
    out[i] = current;
    if (i + 1 == m) break;
    const T cx = x[current], cy = y[current], cz = z[current];
    V best = V{} - T(1);
    for (std::int64_t j = 0; j < np; j += L) {
      const V dx = vload<V>(x + j) - cx;
      const V dy = vload<V>(y + j) - cy;
      const V dz = vload<V>(z + j) - cz;
      const V d = dx * dx + dy * dy + dz * dz;
      const V old = vload<V>(md + j);
      const V now = d < old ? d : old;
      vstore(md + j, now);
      best = now > best ? now : best;
    }
    T b = best[0];
    for (std::int64_t l = 1; l < L; ++l) b = best[l] > b ? best[l] : b;
    std::int64_t j = 0;
    while (j < n && !(md[j] == b)) ++j;
    current = j < n ? j : 0;  // j == n only for a cloud of NaNs
  }
}

// Distances a block at a time (vectorised), then a branch-free scan that appends every index
// inside the ball; stops after the block in which the k-th point was found.
template <typename T, int W>
[[gnu::always_inline]] inline std::int64_t ball_query_body(const T* xyz, std::int64_t n,
                                                           const T* centre, T r2, std::int64_t k,
                                                           std::int64_t* slots) {
  constexpr std::int64_t kBlock = 64;
  thread_local std::vector<std::int64_t> hits;
  hits.resize(static_cast<std::size_t>(k + kBlock));
  const T c0 = centre[0], c1 = centre[1], c2 = centre[2];
  std::int64_t found = 0;
  T d[kBlock];
  for (std::int64_t s = 0; s < n && found < k; s += kBlock) {
    const std::int64_t e = std::min(n, s + kBlock);
    const T* p = xyz + 3 * s;
    for (std::int64_t j = 0; j < e - s; ++j) {
      const T dx = p[3 * j] - c0;
      const T dy = p[3 * j + 1] - c1;
      const T dz = p[3 * j + 2] - c2;
      d[j] = dx * dx + dy * dy + dz * dz;
    }
    for (std::int64_t j = 0; j < e - s; ++j) {
      hits[static_cast<std::size_t>(found)] = s + j;
      found += d[j] < r2 ? 1 : 0;
    }
  }
  found = std::min(found, k);
  if (found == 0) {  // a centre that is not a cloud point and has an empty ball
    T best = std::numeric_limits<T>::infinity();
    std::int64_t nearest = 0;
    for (std::int64_t j = 0; j < n; ++j) {
      const T dx = xyz[3 * j] - c0;
      const T dy = xyz[3 * j + 1] - c1;
      const T dz = xyz[3 * j + 2] - c2;
      const T dd = dx * dx + dy * dy + dz * dz;
      if (dd < best) {
        best = dd;
        nearest = j;
      }
    }
    std::fill(slots, slots + k, nearest);
    return 0;
  }
  std::copy(hits.begin(), hits.begin() + found, slots);
  std::fill(slots + found, slots + k, hits[0]);
  return found;
}

REORIENT_ISA_VARIANTS(void, fps_f32,
                      (const float* xyz, std::int64_t n, std::int64_t m, std::int64_t start,
                       std::int64_t* out),
                      (xyz, n, m, start, out), fps_body<float, W>)
REORIENT_ISA_VARIANTS(void, fps_f64,
                      (const double* xyz, std::int64_t n, std::int64_t m, std::int64_t start,
                       std::int64_t* out),
                      (xyz, n, m, start, out), fps_body<double, W>)
REORIENT_ISA_VARIANTS(std::int64_t, bq_f32,
                      (const float* xyz, std::int64_t n, const float* centre, float r2,
                       std::int64_t k, std::int64_t* slots),
                      (xyz, n, centre, r2, k, slots), ball_query_body<float, W>)
REORIENT_ISA_VARIANTS(std::int64_t, bq_f64,
                      (const double* xyz, std::int64_t n, const double* centre, double r2,
                       std::int64_t k, std::int64_t* slots),
                      (xyz, n, centre, r2, k, slots), ball_query_body<double, W>)

}  // namespace

void farthest_point_sample(const float* xyz, std::int64_t n, std::int64_t m, std::int64_t start,
                           std::int64_t* out) {
  REORIENT_ISA_CALL(fps_f32, (xyz, n, m, start, out));
}
void farthest_point_sample(const double* xyz, std::int64_t n, std::int64_t m, std::int64_t start,
                           std::int64_t* out) {
  REORIENT_ISA_CALL(fps_f64, (xyz, n, m, start, out));
}
std::int64_t ball_query(const float* xyz, std::int64_t n, const float* centre, float r2,
                        std::int64_t k, std::int64_t* slots) {
  REORIENT_ISA_CALL(bq_f32, (xyz, n, centre, r2, k, slots));
}
std::int64_t ball_query(const double* xyz, std::int64_t n, const double* centre, double r2,
                        std::int64_t k, std::int64_t* slots) {
  REORIENT_ISA_CALL(bq_f64, (xyz, n, centre, r2, k, slots));
}

}  // namespace reorient::nn::kernels
