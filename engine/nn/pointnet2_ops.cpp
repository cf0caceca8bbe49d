#include "engine/nn/pointnet2_ops.h"

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>

#include "engine/nn/pointnet2_kernels.h"

namespace reorient::nn {
namespace detail {

const Pointnet2Kernels& pointnet2_ops(const c10::Device& device) {
#ifdef REORIENT_WITH_CUDA
  if (device.is_cuda()) return cuda_pointnet2_kernels();
#endif
  TORCH_CHECK(!device.is_cuda(),
              "pointnet2 ops: got a CUDA tensor, but reorient was built without CUDA kernels "
              "(they are selected only when building with -DREORIENT_WITH_CUDA=ON against a CUDA "
              "libtorch); move the tensors to the CPU with .cpu()");
  TORCH_CHECK(device.is_cpu(), "pointnet2 ops: no kernels for device ", device.str());
  return cpu_pointnet2_kernels();
}

}  // namespace detail

namespace {

void check_points(const torch::Tensor& t, const char* fn, const char* name) {
  TORCH_CHECK(t.defined(), fn, ": ", name, " is undefined");
  TORCH_CHECK(t.dim() == 3 && t.size(2) == 3, fn, ": ", name, " must be (B, N, 3), got ",
              t.sizes());
  TORCH_CHECK(t.scalar_type() == torch::kFloat || t.scalar_type() == torch::kDouble, fn, ": ", name,
              " must be float32 or float64, got ", t.scalar_type());
  TORCH_CHECK(t.numel() == 0 || torch::isfinite(t).all().item<bool>(), fn, ": ", name,
              " contains NaN or infinite values");
}

void check_indices(const torch::Tensor& idx, const torch::Tensor& values, const char* fn) {
  TORCH_CHECK(idx.defined(), fn, ": idx is undefined");
  TORCH_CHECK(idx.scalar_type() == torch::kLong, fn, ": idx must be int64, got ",
              idx.scalar_type());
  TORCH_CHECK(idx.dim() >= 2 && idx.size(0) == values.size(0), fn,
              ": idx must be (B, ...) with B = ", values.size(0), ", got ", idx.sizes());
  TORCH_CHECK(idx.device() == values.device(), fn, ": idx is on ", idx.device(),
              " but the values are on ", values.device());
  if (idx.numel() > 0) {
    const int64_t lo = idx.min().item<int64_t>();
    const int64_t hi = idx.max().item<int64_t>();
    TORCH_CHECK(lo >= 0 && hi < values.size(1), fn, ": idx must lie in [0, ", values.size(1),
                "), got values in [", lo, ", ", hi, "]");
  }
}

}  // namespace

FpsOptions FpsOptions::random(std::uint64_t seed) {
  FpsOptions o;
  o.random_start = true;
  o.generator = at::make_generator<at::CPUGeneratorImpl>(seed);
  return o;
}

torch::Tensor farthest_point_sample(const torch::Tensor& xyz, std::int64_t m,
                                    const FpsOptions& options) {
  constexpr const char* kFn = "farthest_point_sample";
  check_points(xyz, kFn, "xyz");
  const int64_t batch = xyz.size(0);
  const int64_t n = xyz.size(1);
  TORCH_CHECK(m >= 1 && m <= n, kFn, ": m must be in [1, N = ", n, "], got ", m);
  torch::NoGradGuard no_grad;
  const torch::Tensor points = xyz.detach().contiguous();
  const auto& kernels = detail::pointnet2_ops(points.device());
  const auto long_cpu = torch::TensorOptions().dtype(torch::kLong);
  torch::Tensor start = options.random_start
                            ? torch::randint(n, {batch}, options.generator, long_cpu)
                            : torch::zeros({batch}, long_cpu);
  start = start.to(points.device());
  torch::Tensor out = torch::empty({batch, m}, points.options().dtype(torch::kLong));
  kernels.farthest_point_sample(points, start, out);
  return out;
}

torch::Tensor ball_query(const torch::Tensor& xyz, const torch::Tensor& centres, double radius,
                         std::int64_t k) {
  constexpr const char* kFn = "ball_query";
  check_points(xyz, kFn, "xyz");
  check_points(centres, kFn, "centres");
  TORCH_CHECK(centres.size(0) == xyz.size(0), kFn, ": centres has batch ", centres.size(0),
              " but xyz has batch ", xyz.size(0));
  TORCH_CHECK(centres.scalar_type() == xyz.scalar_type(), kFn, ": centres is ",
              centres.scalar_type(), " but xyz is ", xyz.scalar_type());
  TORCH_CHECK(centres.device() == xyz.device(), kFn, ": centres is on ", centres.device(),
              " but xyz is on ", xyz.device());
  TORCH_CHECK(std::isfinite(radius) && radius > 0, kFn, ": radius must be > 0, got ", radius);
  TORCH_CHECK(k >= 1, kFn, ": k must be >= 1, got ", k);
  TORCH_CHECK(xyz.size(1) >= 1 || centres.size(1) == 0, kFn, ": xyz has no points");
  torch::NoGradGuard no_grad;
  const torch::Tensor points = xyz.detach().contiguous();
  const torch::Tensor queries = centres.detach().contiguous();
  const auto& kernels = detail::pointnet2_ops(points.device());
  torch::Tensor out =
      torch::empty({xyz.size(0), centres.size(1), k}, points.options().dtype(torch::kLong));
  kernels.ball_query(points, queries, radius, out);
  return out;
}

torch::Tensor gather_points(const torch::Tensor& values, const torch::Tensor& idx) {
  constexpr const char* kFn = "gather_points";
  TORCH_CHECK(values.defined() && values.dim() == 3, kFn, ": values must be (B, N, C), got ",
              values.defined() ? values.sizes() : c10::IntArrayRef{});
  check_indices(idx, values, kFn);
  const int64_t batch = values.size(0);
  const int64_t n = values.size(1);
  const int64_t c = values.size(2);
  // Offset each cloud's indices into the flattened (B·N, C) table so one index_select (whose
  // backward is an index_add, i.e. a scatter-add) serves the whole batch.
  const torch::Tensor offsets = torch::arange(batch, idx.options()).mul_(n).view({batch, 1});
  const torch::Tensor flat = (idx.reshape({batch, -1}) + offsets).reshape({-1});
  std::vector<int64_t> shape(idx.sizes().begin(), idx.sizes().end());
  shape.push_back(c);
  return values.reshape({batch * n, c}).index_select(0, flat).view(shape);
}

torch::Tensor group_relative(const torch::Tensor& xyz, const torch::Tensor& centres,
                             const torch::Tensor& features, const torch::Tensor& idx) {
  constexpr const char* kFn = "group_relative";
  TORCH_CHECK(xyz.defined() && xyz.dim() == 3 && xyz.size(2) == 3, kFn, ": xyz must be (B, N, 3)");
  TORCH_CHECK(centres.defined() && centres.dim() == 3 && centres.size(2) == 3 &&
                  centres.size(0) == xyz.size(0),
              kFn, ": centres must be (B, M, 3) with the batch of xyz");
  TORCH_CHECK(idx.defined() && idx.dim() == 3 && idx.size(0) == xyz.size(0) &&
                  idx.size(1) == centres.size(1),
              kFn, ": idx must be (B, M, K) matching centres (B, M, 3), got ",
              idx.defined() ? idx.sizes() : c10::IntArrayRef{});
  TORCH_CHECK(centres.scalar_type() == xyz.scalar_type(), kFn, ": centres is ",
              centres.scalar_type(), " but xyz is ", xyz.scalar_type());
  torch::Tensor table = xyz;
  torch::Tensor shift = centres;
  if (features.defined()) {
    TORCH_CHECK(
        features.dim() == 3 && features.size(0) == xyz.size(0) && features.size(1) == xyz.size(1),
        kFn, ": features must be (B, N, C) matching xyz ", xyz.sizes(), ", got ", features.sizes());
    TORCH_CHECK(features.scalar_type() == xyz.scalar_type(), kFn, ": features is ",
                features.scalar_type(), " but xyz is ", xyz.scalar_type());
    // One gather of [xyz, features] (B, N, 3 + C) instead of two gathers and a concatenation of
    // the (B, M, K, ·) results; the centre is subtracted from the first three channels only.
    table = torch::cat({xyz, features}, 2);
    shift = torch::cat(
        {centres, centres.new_zeros({centres.size(0), centres.size(1), features.size(2)})}, 2);
  }
  // In place on the fresh gather result: neither index_select nor sub_ needs that buffer for
  // its backward, so this saves one (B, M, K, 3 + C) tensor.
  return gather_points(table, idx).sub_(shift.unsqueeze(2));
}

}  // namespace reorient::nn
