#include "engine/nn/pointnet2_ops.h"

#include <ATen/CPUGeneratorImpl.h>
#include <ATen/Dispatch.h>
#include <ATen/Parallel.h>

#include <algorithm>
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

// Elements of work below which a parallel_for chunk is not worth a thread hand-off.
constexpr int64_t kMinElementsPerTask = 1 << 15;
// Channels per backward scatter task: a few cache lines of each row, split finely enough for
// two or more threads to share a small batch.
constexpr int64_t kScatterChannels = 64;

// parallel_for grain over the (cloud, centre) rows of k neighbours × c channels each.
int64_t row_grain(int64_t k, int64_t c) {
  return std::max<int64_t>(1, kMinElementsPerTask / std::max<int64_t>(1, k * c));
}

struct GatherMinusCentre : torch::autograd::Function<GatherMinusCentre> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& values,
                               const torch::Tensor& shift, const torch::Tensor& idx) {
    const torch::Tensor v = values.detach().contiguous();
    const torch::Tensor s = shift.detach().contiguous();
    const torch::Tensor i = idx.contiguous();
    ctx->save_for_backward({i});
    ctx->saved_data["n"] = v.size(1);
    const int64_t batch = v.size(0), n = v.size(1), c = v.size(2);
    const int64_t m = i.size(1), k = i.size(2);
    torch::Tensor out = torch::empty({batch, m, k, c}, v.options());
    const int64_t grain = row_grain(k, c);
    AT_DISPATCH_FLOATING_TYPES(v.scalar_type(), "gather_minus_centre", [&] {
      const scalar_t* pv = v.data_ptr<scalar_t>();
      const scalar_t* ps = s.data_ptr<scalar_t>();
      const int64_t* pi = i.data_ptr<int64_t>();
      scalar_t* po = out.data_ptr<scalar_t>();
      at::parallel_for(0, batch * m, grain, [&](int64_t lo, int64_t hi) {
        for (int64_t row = lo; row < hi; ++row) {
          const scalar_t* centre = ps + row * c;
          const scalar_t* cloud = pv + (row / m) * n * c;
          for (int64_t j = 0; j < k; ++j) {
            const scalar_t* src = cloud + pi[row * k + j] * c;
            scalar_t* dst = po + (row * k + j) * c;
            for (int64_t ch = 0; ch < c; ++ch) dst[ch] = src[ch] - centre[ch];
          }
        }
      });
    });
    return out;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::Tensor i = ctx->get_saved_variables()[0];
    const int64_t n = ctx->saved_data["n"].toInt();
    const torch::Tensor g = grads[0].detach().contiguous();
    const int64_t batch = g.size(0), m = g.size(1), k = g.size(2), c = g.size(3);
    torch::Tensor d_values, d_shift;
    AT_DISPATCH_FLOATING_TYPES(g.scalar_type(), "gather_minus_centre_backward", [&] {
      const scalar_t* pg = g.data_ptr<scalar_t>();
      const int64_t* pi = i.data_ptr<int64_t>();
      if (ctx->needs_input_grad(1)) {
        // d shift[row] = −Σ_j g[row, j]
        d_shift = torch::empty({batch, m, c}, g.options());
        scalar_t* pd = d_shift.data_ptr<scalar_t>();
        at::parallel_for(0, batch * m, row_grain(k, c), [&](int64_t lo, int64_t hi) {
          for (int64_t row = lo; row < hi; ++row) {
            scalar_t* d = pd + row * c;
            for (int64_t ch = 0; ch < c; ++ch) d[ch] = 0;
            for (int64_t j = 0; j < k; ++j) {
              const scalar_t* src = pg + (row * k + j) * c;
              for (int64_t ch = 0; ch < c; ++ch) d[ch] -= src[ch];
            }
          }
        });
      }
      if (ctx->needs_input_grad(0)) {
        // d values[b, idx[b, r, j]] += g[b, r, j]: one task per (cloud, channel block), each
        // walking its cloud's rows in order, so no two tasks write the same element.
        d_values = torch::zeros({batch, n, c}, g.options());
        scalar_t* pd = d_values.data_ptr<scalar_t>();
        const int64_t blocks = (c + kScatterChannels - 1) / kScatterChannels;
        at::parallel_for(0, batch * blocks, 1, [&](int64_t lo, int64_t hi) {
          for (int64_t task = lo; task < hi; ++task) {
            const int64_t b = task / blocks;
            const int64_t c0 = (task % blocks) * kScatterChannels;
            const int64_t c1 = std::min(c, c0 + kScatterChannels);
            scalar_t* cloud = pd + b * n * c;
            for (int64_t r = b * m * k; r < (b + 1) * m * k; ++r) {
              const scalar_t* src = pg + r * c;
              scalar_t* dst = cloud + pi[r] * c;
              for (int64_t ch = c0; ch < c1; ++ch) dst[ch] += src[ch];
            }
          }
        });
      }
    });
    return {d_values, d_shift, torch::Tensor()};
  }
};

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

torch::Tensor gather_minus_centre(const torch::Tensor& values, const torch::Tensor& shift,
                                  const torch::Tensor& idx) {
  constexpr const char* kFn = "gather_minus_centre";
  TORCH_CHECK(values.defined() && values.dim() == 3, kFn, ": values must be (B, N, C), got ",
              values.defined() ? values.sizes() : c10::IntArrayRef{});
  check_indices(idx, values, kFn);
  TORCH_CHECK(idx.dim() == 3, kFn, ": idx must be (B, M, K), got ", idx.sizes());
  TORCH_CHECK(shift.defined() && shift.dim() == 3 && shift.size(0) == values.size(0) &&
                  shift.size(1) == idx.size(1) && shift.size(2) == values.size(2),
              kFn, ": shift must be (B, M, C) = (", values.size(0), ", ", idx.size(1), ", ",
              values.size(2), "), got ", shift.defined() ? shift.sizes() : c10::IntArrayRef{});
  TORCH_CHECK(shift.scalar_type() == values.scalar_type() && shift.device() == values.device(),
              kFn, ": shift must share the dtype and device of values");
  if (!values.device().is_cpu() || !values.is_floating_point())
    return gather_points(values, idx) - shift.unsqueeze(2);
  return GatherMinusCentre::apply(values, shift, idx);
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
  return gather_minus_centre(table, shift, idx);
}

}  // namespace reorient::nn
