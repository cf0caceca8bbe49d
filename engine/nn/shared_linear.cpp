#include "engine/nn/shared_linear.h"

#include <ATen/Parallel.h>

#include <algorithm>

namespace reorient::nn {
namespace {

// Multiply-adds below which a thread hand-off costs more than it saves.
constexpr int64_t kMinMacsToSplit = int64_t{1} << 18;

int64_t row_blocks(int64_t rows, int64_t macs) {
  if (macs < kMinMacsToSplit || at::in_parallel_region()) return 1;
  return std::max<int64_t>(1, std::min<int64_t>(at::get_num_threads(), rows));
}

int64_t block_start(int64_t rows, int64_t blocks, int64_t t) { return rows * t / blocks; }

// out = a·b with the rows of a (and out) cut into `blocks` blocks, one GEMM per block. a and out
// are contiguous, neither requires grad (the worker threads run with autograd's default mode).
void mm_by_rows(const torch::Tensor& a, const torch::Tensor& b, torch::Tensor& out,
                int64_t blocks) {
  if (blocks <= 1) {
    at::mm_out(out, a, b);
    return;
  }
  const int64_t rows = a.size(0);
  at::parallel_for(0, blocks, 1, [&](int64_t lo, int64_t hi) {
    for (int64_t t = lo; t < hi; ++t) {
      const int64_t r0 = block_start(rows, blocks, t);
      const int64_t r1 = block_start(rows, blocks, t + 1);
      torch::Tensor o = out.narrow(0, r0, r1 - r0);
      at::mm_out(o, a.narrow(0, r0, r1 - r0), b);
    }
  });
}

// aᵀ·b summed over row blocks: (C_a, C_b) from a (R, C_a), b (R, C_b), both contiguous.
torch::Tensor tn_by_rows(const torch::Tensor& a, const torch::Tensor& b, int64_t blocks) {
  if (blocks <= 1) return at::mm(a.t(), b);
  const int64_t rows = a.size(0);
  torch::Tensor partial = torch::empty({blocks, a.size(1), b.size(1)}, a.options());
  at::parallel_for(0, blocks, 1, [&](int64_t lo, int64_t hi) {
    for (int64_t t = lo; t < hi; ++t) {
      const int64_t r0 = block_start(rows, blocks, t);
      const int64_t r1 = block_start(rows, blocks, t + 1);
      torch::Tensor o = partial.select(0, t);
      at::mm_out(o, a.narrow(0, r0, r1 - r0).t(), b.narrow(0, r0, r1 - r0));
    }
  });
  return partial.sum(0);
}

struct RowParallelLinear : torch::autograd::Function<RowParallelLinear> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& w) {
    ctx->save_for_backward({x, w});
    const torch::Tensor a = x.detach().contiguous();
    const torch::Tensor wd = w.detach();
    torch::Tensor y = torch::empty({x.size(0), w.size(0)}, x.options());
    mm_by_rows(a, wd.t(), y, row_blocks(a.size(0), a.numel() * w.size(0)));
    return y;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor x = saved[0].detach().contiguous();
    const torch::Tensor w = saved[1].detach();
    const torch::Tensor dy = grads[0].detach().contiguous();
    const int64_t blocks = row_blocks(x.size(0), x.numel() * w.size(0));
    torch::Tensor dx, dw;
    if (ctx->needs_input_grad(0)) {
      dx = torch::empty_like(x);
      mm_by_rows(dy, w, dx, blocks);
    }
    if (ctx->needs_input_grad(1)) dw = tn_by_rows(dy, x, blocks);
    return {dx, dw};
  }
};

// x·wᵀ as a 1×1 convolution of the channels-last (n, C_in, R/n, 1) view of the rows (see the
// header); autograd runs the convolution's backward, also on oneDNN.
torch::Tensor onednn_linear(const torch::Tensor& x, const torch::Tensor& w) {
  const int64_t rows = x.size(0), cin = x.size(1), cout = w.size(0);
  int64_t n = 16;
  while (n > 1 && rows % n != 0) n /= 2;
  const torch::Tensor image = x.contiguous().view({n, rows / n, 1, cin}).permute({0, 3, 1, 2});
  const torch::Tensor out = at::conv2d(image, w.reshape({cout, cin, 1, 1}));
  return out.permute({0, 2, 3, 1}).reshape({rows, cout});
}

void check_linear(const torch::Tensor& x, const torch::Tensor& w, const char* fn) {
  TORCH_CHECK(x.defined() && w.defined(), fn, ": undefined input");
  TORCH_CHECK(x.dim() == 2 && w.dim() == 2 && x.size(1) == w.size(1), fn,
              ": x must be (R, C_in) and w (C_out, C_in), got x ", x.sizes(), " and w ",
              w.sizes());
  TORCH_CHECK(x.is_floating_point() && x.scalar_type() == w.scalar_type(), fn,
              ": x and w must share one floating dtype, got ", x.scalar_type(), " and ",
              w.scalar_type());
  TORCH_CHECK(x.device() == w.device(), fn, ": x is on ", x.device(), " but w on ", w.device());
}

}  // namespace

torch::Tensor row_parallel_linear(const torch::Tensor& x, const torch::Tensor& w) {
  check_linear(x, w, "row_parallel_linear");
  // A GPU GEMM already uses the whole device.
  if (!x.device().is_cpu()) return torch::mm(x, w.t());
  return RowParallelLinear::apply(x, w);
}

torch::Tensor shared_linear(const torch::Tensor& x, const torch::Tensor& w) {
  check_linear(x, w, "shared_linear");
  if (!x.device().is_cpu()) return torch::mm(x, w.t());
  if (x.scalar_type() == torch::kFloat && at::globalContext().userEnabledMkldnn() &&
      x.size(0) * x.size(1) * w.size(0) >= kMinMacsToSplit)
    return onednn_linear(x, w);
  return RowParallelLinear::apply(x, w);
}

}  // namespace reorient::nn
