// CPU kernels of the PointNet++ primitives. The conventions (tie-breaking, d² < r², padding) are
// documented in pointnet2_ops.h; the brute-force references in tests/nn/pointnet2_ops_test.cpp pin
// them down. Arguments arrive contiguous, of one floating dtype, already validated.
#include <ATen/Dispatch.h>
#include <ATen/Parallel.h>

#include <algorithm>
#include <limits>
#include <vector>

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

template <typename scalar_t>
inline scalar_t squared_distance(const scalar_t* a, const scalar_t* b) {
  const scalar_t dx = a[0] - b[0];
  const scalar_t dy = a[1] - b[1];
  const scalar_t dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

// One sequential FPS per cloud; clouds are independent, so the batch is split across threads.
// Cost O(M·N) per cloud, memory O(N) per thread for the running distance to the selected set.
template <typename scalar_t>
void farthest_point_sample_impl(const at::Tensor& xyz, const at::Tensor& start, at::Tensor& out) {
  const int64_t batch = xyz.size(0);
  const int64_t n = xyz.size(1);
  const int64_t m = out.size(1);
  const auto points = xyz.accessor<scalar_t, 3>();
  const auto first = start.accessor<int64_t, 1>();
  auto selected = out.accessor<int64_t, 2>();

  at::parallel_for(0, batch, grain_for(n * m), [&](int64_t begin, int64_t end) {
    std::vector<scalar_t> min_dist(static_cast<std::size_t>(n));
    for (int64_t b = begin; b < end; ++b) {
      const scalar_t* cloud = points[b].data();  // (N, 3) row-major
      auto row = selected[b];
      std::fill(min_dist.begin(), min_dist.end(), std::numeric_limits<scalar_t>::infinity());
      int64_t current = first[b];
      for (int64_t i = 0; i < m; ++i) {
        row[i] = current;
        if (i + 1 == m) break;  // the last pick needs no distance update
        const scalar_t* c = cloud + 3 * current;
        scalar_t best = -1;
        int64_t best_index = 0;
        for (int64_t j = 0; j < n; ++j) {
          const scalar_t d = squared_distance(cloud + 3 * j, c);
          scalar_t& md = min_dist[static_cast<std::size_t>(j)];
          if (d < md) md = d;
          if (md > best) {  // strict: ties keep the lowest index
            best = md;
            best_index = j;
          }
        }
        current = best_index;
      }
    }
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
  const auto points = xyz.accessor<scalar_t, 3>();
  const auto queries = centres.accessor<scalar_t, 3>();
  auto result = out.accessor<int64_t, 3>();

  at::parallel_for(0, rows, grain_for(n), [&](int64_t begin, int64_t end) {
    for (int64_t row = begin; row < end; ++row) {
      const int64_t b = row / m;
      const int64_t c = row % m;
      const scalar_t* cloud = points[b].data();
      const scalar_t* centre = queries[b][c].data();
      int64_t* slots = result[b][c].data();
      int64_t found = 0;
      for (int64_t j = 0; j < n && found < k; ++j) {
        if (squared_distance(cloud + 3 * j, centre) < r2) {
          if (found == 0) std::fill(slots, slots + k, j);  // pad with the first hit
          slots[found++] = j;
        }
      }
      if (found == 0) {  // a centre that is not a cloud point and has an empty ball
        scalar_t best = std::numeric_limits<scalar_t>::infinity();
        int64_t nearest = 0;
        for (int64_t j = 0; j < n; ++j) {
          const scalar_t d = squared_distance(cloud + 3 * j, centre);
          if (d < best) {
            best = d;
            nearest = j;
          }
        }
        std::fill(slots, slots + k, nearest);
      }
    }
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
