// CPU kernels of the PointNet++ primitives: the batch split over torch's threads, each cloud or
// centre done by the per-cloud kernels of cloud_kernels.h (ISA-dispatched). The conventions
// (tie-breaking, d² < r², padding) are documented in pointnet2_ops.h; the brute-force references
// in tests/nn/pointnet2_ops_test.cpp pin them down. Arguments arrive contiguous, of one floating
// dtype, already validated.
#include <ATen/Dispatch.h>
#include <ATen/Parallel.h>

#include <algorithm>

#include "engine/nn/cloud_kernels.h"
#include "engine/nn/pointnet2_kernels.h"

namespace reorient::nn::detail {
namespace {

// Point-distance evaluations below which a parallel_for chunk is not worth a thread hand-off
// (the role of at::internal::GRAIN_SIZE for ATen's element-wise kernels). Small problems run
// inline; this matters on a loaded machine, where every OpenMP region can stall on a thread that
// is not scheduled.
constexpr int64_t kMinDistancesPerTask = 1 << 16;

int64_t grain_for(int64_t distances_per_item) {
  return std::max<int64_t>(1, kMinDistancesPerTask / std::max<int64_t>(1, distances_per_item));
}

// One sequential FPS per cloud (cloud_kernels.h); clouds are independent, so the batch is split
// across threads. Cost O(M·N) per cloud.
template <typename scalar_t>
void farthest_point_sample_impl(const at::Tensor& xyz, const at::Tensor& start, at::Tensor& out) {
  const int64_t batch = xyz.size(0);
  const int64_t n = xyz.size(1);
  const int64_t m = out.size(1);
  const scalar_t* points = xyz.data_ptr<scalar_t>();
  const int64_t* first = start.data_ptr<int64_t>();
  int64_t* selected = out.data_ptr<int64_t>();
  at::parallel_for(0, batch, grain_for(n * m), [&](int64_t begin, int64_t end) {
    for (int64_t b = begin; b < end; ++b)
      kernels::farthest_point_sample(points + b * n * 3, n, m, first[b], selected + b * m);
  });
}

// Each (cloud, centre) pair is independent, so the work is split over B·M rows (a finer grain
// than the batch alone, which keeps both cores busy for small batches). Cost O(N) per centre
// at worst; the scan stops once K points are found.
template <typename scalar_t>
void ball_query_impl(const at::Tensor& xyz, const at::Tensor& centres, double radius,
                     at::Tensor& out) {
  const int64_t n = xyz.size(1);
  const int64_t m = centres.size(1);
  const int64_t k = out.size(2);
  const int64_t rows = centres.size(0) * m;
  const scalar_t r2 = static_cast<scalar_t>(radius * radius);
  const scalar_t* points = xyz.data_ptr<scalar_t>();
  const scalar_t* queries = centres.data_ptr<scalar_t>();
  int64_t* result = out.data_ptr<int64_t>();
  at::parallel_for(0, rows, grain_for(n), [&](int64_t begin, int64_t end) {
    for (int64_t row = begin; row < end; ++row)
      kernels::ball_query(points + (row / m) * n * 3, n, queries + row * 3, r2, k,
                          result + row * k);
  });
}

void farthest_point_sample_cpu(const at::Tensor& xyz, const at::Tensor& start, at::Tensor& out) {
  AT_DISPATCH_FLOATING_TYPES(xyz.scalar_type(), "farthest_point_sample_cpu",
                             [&] { farthest_point_sample_impl<scalar_t>(xyz, start, out); });
}

void ball_query_cpu(const at::Tensor& xyz, const at::Tensor& centres, double radius,
                    at::Tensor& out) {
  AT_DISPATCH_FLOATING_TYPES(xyz.scalar_type(), "ball_query_cpu",
                             [&] { ball_query_impl<scalar_t>(xyz, centres, radius, out); });
}

}  // namespace

const Pointnet2Kernels& cpu_pointnet2_kernels() {
  static const Pointnet2Kernels kernels{&farthest_point_sample_cpu, &ball_query_cpu};
  return kernels;
}

}  // namespace reorient::nn::detail
