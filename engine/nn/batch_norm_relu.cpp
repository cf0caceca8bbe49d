#include "engine/nn/batch_norm_relu.h"

#include <ATen/Dispatch.h>
#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace reorient::nn {
namespace {

using torch::Tensor;
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// Elements below which a pass runs on the calling thread.
constexpr int64_t kMinElementsToSplit = int64_t{1} << 15;

int64_t blocks_for(int64_t items, int64_t elements) {
  if (elements < kMinElementsToSplit || at::in_parallel_region()) return 1;
  return std::max<int64_t>(1, std::min<int64_t>(at::get_num_threads(), items));
}

// f(block, begin, end) over `blocks` contiguous ranges of [0, items), in parallel. The ranges
// depend only on `blocks`, so per-block partial sums combine in a fixed order.
template <class F>
void for_blocks(int64_t items, int64_t blocks, const F& f) {
  at::parallel_for(0, blocks, 1, [&](int64_t lo, int64_t hi) {
    for (int64_t t = lo; t < hi; ++t) f(t, items * t / blocks, items * (t + 1) / blocks);
  });
}

// Sums over blocks of per-block (2, C) partials -> (2, C).
std::vector<double> combine(const std::vector<double>& partial, int64_t blocks, int64_t c) {
  std::vector<double> total(static_cast<std::size_t>(2 * c), 0.0);
  for (int64_t t = 0; t < blocks; ++t)
    for (int64_t j = 0; j < 2 * c; ++j) total[j] += partial[t * 2 * c + j];
  return total;
}

// Rows summed in T before the partial sums (in double) take them: short enough for float
// accumulation to stay exact to a few ulps, long enough to amortise the flush.
constexpr int64_t kRowsPerFlush = 32;

// Two per-channel sums over the rows of an (R, C) problem -> (2, C). add_row(r, a, b) adds row
// r's terms to the T accumulators a and b (C each), which are flushed into double every
// kRowsPerFlush rows; the rows are split over threads and the blocks combined in order. Keeping
// the inner loop all T is what lets the compiler vectorise it.
template <typename T, class AddRow>
std::vector<double> sum_over_rows(int64_t rows, int64_t c, const AddRow& add_row) {
  const int64_t blocks = blocks_for(rows, rows * c);
  std::vector<double> partial(static_cast<std::size_t>(blocks * 2 * c), 0.0);
  for_blocks(rows, blocks, [&](int64_t t, int64_t r0, int64_t r1) {
    std::vector<T> acc(static_cast<std::size_t>(2 * c));
    double* s = partial.data() + t * 2 * c;
    for (int64_t f0 = r0; f0 < r1; f0 += kRowsPerFlush) {
      std::fill(acc.begin(), acc.end(), T(0));
      const int64_t f1 = std::min(r1, f0 + kRowsPerFlush);
      for (int64_t r = f0; r < f1; ++r) add_row(r, acc.data(), acc.data() + c);
      for (int64_t j = 0; j < 2 * c; ++j) s[j] += static_cast<double>(acc[j]);
    }
  });
  return combine(partial, blocks, c);
}

// Batch mean and biased variance per channel of y (R, C), one pass shifted by the first row.
template <typename T>
void batch_moments(const T* y, int64_t rows, int64_t c, double* mean, double* var) {
  const std::vector<double> s =
      sum_over_rows<T>(rows, c, [&](int64_t r, T* __restrict__ a1, T* __restrict__ a2) {
        const T* __restrict__ row = y + r * c;
        const T* __restrict__ first = y;
        for (int64_t j = 0; j < c; ++j) {
          const T d = row[j] - first[j];
          a1[j] += d;
          a2[j] += d * d;
        }
      });
  for (int64_t j = 0; j < c; ++j) {
    const double m = s[j] / static_cast<double>(rows);
    mean[j] = static_cast<double>(y[j]) + m;
    var[j] = std::max(0.0, s[c + j] / static_cast<double>(rows) - m * m);
  }
}

// The per-channel coefficients of one call: pre = y·scale + shift = γ·x̂ + β, x̂ = (y − mean)·invstd.
template <typename T>
struct Coefficients {
  std::vector<T> scale, shift, mean, invstd;
  Coefficients(const Tensor& mean_d, const Tensor& invstd_d, const Tensor& weight,
               const Tensor& bias) {
    const int64_t c = mean_d.size(0);
    const double* m = mean_d.data_ptr<double>();
    const double* is = invstd_d.data_ptr<double>();
    const T* g = weight.data_ptr<T>();
    const T* b = bias.data_ptr<T>();
    scale.resize(c);
    shift.resize(c);
    mean.resize(c);
    invstd.resize(c);
    for (int64_t j = 0; j < c; ++j) {
      const double s = static_cast<double>(g[j]) * is[j];
      scale[j] = static_cast<T>(s);
      shift[j] = static_cast<T>(static_cast<double>(b[j]) - m[j] * s);
      mean[j] = static_cast<T>(m[j]);
      invstd[j] = static_cast<T>(is[j]);
    }
  }
};

template <typename T>
void forward_rows(const T* y, int64_t rows, int64_t c, const Coefficients<T>& k, T* out) {
  const T* __restrict__ scale = k.scale.data();
  const T* __restrict__ shift = k.shift.data();
  for_blocks(rows, blocks_for(rows, rows * c), [&](int64_t, int64_t r0, int64_t r1) {
    for (int64_t r = r0; r < r1; ++r) {
      const T* __restrict__ in = y + r * c;
      T* __restrict__ o = out + r * c;
      for (int64_t j = 0; j < c; ++j) o[j] = std::max(T(0), in[j] * scale[j] + shift[j]);
    }
  });
}

// Per group of k rows: out = max over the rows of pre (then rectified), arg = its first row.
template <typename T>
void forward_pooled(const T* y, int64_t groups, int64_t k, int64_t c, const Coefficients<T>& co,
                    T* out, int32_t* arg) {
  const T* __restrict__ scale = co.scale.data();
  const T* __restrict__ shift = co.shift.data();
  for_blocks(groups, blocks_for(groups, groups * k * c), [&](int64_t, int64_t g0, int64_t g1) {
    for (int64_t g = g0; g < g1; ++g) {
      const T* __restrict__ block = y + g * k * c;
      T* __restrict__ best = out + g * c;
      int32_t* __restrict__ at = arg + g * c;
      for (int64_t j = 0; j < c; ++j) {
        best[j] = block[j] * scale[j] + shift[j];
        at[j] = 0;
      }
      for (int64_t i = 1; i < k; ++i) {
        const T* __restrict__ row = block + i * c;
        const int32_t index = static_cast<int32_t>(i);
        for (int64_t j = 0; j < c; ++j) {
          // Strict: ties keep the first row. The index is blended through an integer mask, a
          // form the vectoriser accepts (a select between int32 values under a float
          // comparison it does not).
          const T pre = row[j] * scale[j] + shift[j];
          const T b = best[j];
          const int32_t mask = -static_cast<int32_t>(pre > b);
          best[j] = pre > b ? pre : b;
          at[j] = (at[j] & ~mask) | (index & mask);
        }
      }
      for (int64_t j = 0; j < c; ++j) best[j] = std::max(T(0), best[j]);
    }
  });
}

// Σ dz' and Σ dz'·x̂ per channel over the rows (dz' = dz where pre > 0, else 0). The select
// has no branch: ReLU's mask is a coin flip per element, a branch would mispredict.
template <typename T>
std::vector<double> reduce_rows(const T* y, const T* dz, int64_t rows, int64_t c,
                                const Coefficients<T>& co) {
  const T* __restrict__ scale = co.scale.data();
  const T* __restrict__ shift = co.shift.data();
  const T* __restrict__ mean = co.mean.data();
  const T* __restrict__ invstd = co.invstd.data();
  return sum_over_rows<T>(rows, c, [&](int64_t r, T* __restrict__ ag, T* __restrict__ agx) {
    const T* __restrict__ in = y + r * c;
    const T* __restrict__ g = dz + r * c;
    for (int64_t j = 0; j < c; ++j) {
      const T pre = in[j] * scale[j] + shift[j];
      const T gv = g[j];
      const T gj = pre > T(0) ? gv : T(0);
      ag[j] += gj;
      agx[j] += gj * ((in[j] - mean[j]) * invstd[j]);
    }
  });
}

// The same sums when dz reaches one row per group and channel (the pooled case).
template <typename T>
std::vector<double> reduce_pooled(const T* y, const T* dz, const T* out, const int32_t* arg,
                                  int64_t groups, int64_t k, int64_t c,
                                  const Coefficients<T>& co) {
  const int64_t blocks = blocks_for(groups, groups * c);
  std::vector<double> partial(static_cast<std::size_t>(blocks * 2 * c), 0.0);
  for_blocks(groups, blocks, [&](int64_t t, int64_t g0, int64_t g1) {
    double* sg = partial.data() + t * 2 * c;
    double* sgx = sg + c;
    for (int64_t g = g0; g < g1; ++g) {
      for (int64_t j = 0; j < c; ++j) {
        if (!(out[g * c + j] > T(0))) continue;
        const T x = y[(g * k + arg[g * c + j]) * c + j];
        const double gj = static_cast<double>(dz[g * c + j]);
        sg[j] += gj;
        sgx[j] += gj * static_cast<double>((x - co.mean[j]) * co.invstd[j]);
      }
    }
  });
  return combine(partial, blocks, c);
}

struct FusedBatchNormRelu : torch::autograd::Function<FusedBatchNormRelu> {
  // k = 0: no pooling; k >= 1: max over groups of k rows.
  static Tensor forward(AutogradContext* ctx, const Tensor& y_in, const Tensor& weight,
                        const Tensor& bias, const Tensor& running_mean, const Tensor& running_var,
                        bool training, double average_factor, double eps, int64_t k) {
    const Tensor y = y_in.detach().contiguous();
    const int64_t rows = y.size(0), c = y.size(1);
    const auto dopt = torch::TensorOptions().dtype(torch::kDouble);
    Tensor mean = torch::empty({c}, dopt), invstd = torch::empty({c}, dopt);
    if (training) {
      Tensor var = torch::empty({c}, dopt);
      AT_DISPATCH_FLOATING_TYPES(y.scalar_type(), "batch_norm_relu_moments", [&] {
        batch_moments<scalar_t>(y.data_ptr<scalar_t>(), rows, c, mean.data_ptr<double>(),
                                var.data_ptr<double>());
      });
      invstd = (var + eps).rsqrt();
      torch::NoGradGuard no_grad;
      const double unbiased = static_cast<double>(rows) / static_cast<double>(rows - 1);
      running_mean.mul_(1 - average_factor).add_(mean.to(running_mean.scalar_type()), average_factor);
      running_var.mul_(1 - average_factor)
          .add_((var * unbiased).to(running_var.scalar_type()), average_factor);
    } else {
      mean.copy_(running_mean.detach());
      invstd = (running_var.detach().to(torch::kDouble) + eps).rsqrt();
    }
    const int64_t groups = k > 0 ? rows / k : rows;
    Tensor out = torch::empty({groups, c}, y.options());
    Tensor arg;
    AT_DISPATCH_FLOATING_TYPES(y.scalar_type(), "batch_norm_relu_forward", [&] {
      const Coefficients<scalar_t> co(mean, invstd, weight.detach(), bias.detach());
      if (k > 0) {
        arg = torch::empty({groups, c}, torch::TensorOptions().dtype(torch::kInt));
        forward_pooled<scalar_t>(y.data_ptr<scalar_t>(), groups, k, c, co,
                                 out.data_ptr<scalar_t>(), arg.data_ptr<int32_t>());
      } else {
        forward_rows<scalar_t>(y.data_ptr<scalar_t>(), rows, c, co, out.data_ptr<scalar_t>());
      }
    });
    // The pooled output is needed for its mask; it goes through save_for_backward, which keeps
    // an output without a reference cycle (out -> grad_fn -> ctx -> out would keep the whole
    // graph alive).
    if (k > 0)
      ctx->save_for_backward({y_in, weight, bias, out});
    else
      ctx->save_for_backward({y_in, weight, bias});
    ctx->saved_data["mean"] = mean;
    ctx->saved_data["invstd"] = invstd;
    ctx->saved_data["training"] = training;
    ctx->saved_data["k"] = k;
    if (k > 0) ctx->saved_data["arg"] = arg;
    return out;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const Tensor y = saved[0].detach().contiguous();
    const Tensor weight = saved[1].detach(), bias = saved[2].detach();
    const Tensor dz = grads[0].detach().contiguous();
    const Tensor mean = ctx->saved_data["mean"].toTensor();
    const Tensor invstd = ctx->saved_data["invstd"].toTensor();
    const bool training = ctx->saved_data["training"].toBool();
    const int64_t k = ctx->saved_data["k"].toInt();
    const int64_t rows = y.size(0), c = y.size(1);
    Tensor dy = torch::empty_like(y);
    Tensor dweight = torch::empty({c}, weight.options());
    Tensor dbias = torch::empty({c}, bias.options());
    AT_DISPATCH_FLOATING_TYPES(y.scalar_type(), "batch_norm_relu_backward", [&] {
      using T = scalar_t;
      const Coefficients<T> co(mean, invstd, weight, bias);
      const T* py = y.data_ptr<T>();
      const T* pdz = dz.data_ptr<T>();
      T* pdy = dy.data_ptr<T>();
      std::vector<double> sums;
      Tensor out, arg;
      if (k > 0) {
        out = saved[3];
        arg = ctx->saved_data["arg"].toTensor();
        sums = reduce_pooled<T>(py, pdz, out.data_ptr<T>(), arg.data_ptr<int32_t>(), rows / k, k,
                                c, co);
      } else {
        sums = reduce_rows<T>(py, pdz, rows, c, co);
      }
      // With batch statistics every row also carries −scale·(mean(dz') + x̂·mean(dz'·x̂)).
      std::vector<T> a(c, T(0)), b(c, T(0));
      if (training)
        for (int64_t j = 0; j < c; ++j) {
          a[j] = static_cast<T>(sums[j] / static_cast<double>(rows));
          b[j] = static_cast<T>(sums[c + j] / static_cast<double>(rows));
        }
      const T* __restrict__ scale = co.scale.data();
      const T* __restrict__ shift = co.shift.data();
      const T* __restrict__ mu = co.mean.data();
      const T* __restrict__ invstd = co.invstd.data();
      const T* __restrict__ pa = a.data();
      const T* __restrict__ pb = b.data();
      if (k > 0) {
        const T* pout = out.data_ptr<T>();
        const int32_t* parg = arg.data_ptr<int32_t>();
        const int64_t groups = rows / k;
        for_blocks(groups, blocks_for(groups, rows * c), [&](int64_t, int64_t g0, int64_t g1) {
          for (int64_t r = g0 * k; r < g1 * k; ++r) {
            const T* __restrict__ in = py + r * c;
            T* __restrict__ d = pdy + r * c;
            for (int64_t j = 0; j < c; ++j)
              d[j] = -scale[j] * (pa[j] + (in[j] - mu[j]) * invstd[j] * pb[j]);
          }
          for (int64_t g = g0; g < g1; ++g)
            for (int64_t j = 0; j < c; ++j)
              if (pout[g * c + j] > T(0))
                pdy[(g * k + parg[g * c + j]) * c + j] += scale[j] * pdz[g * c + j];
        });
      } else {
        for_blocks(rows, blocks_for(rows, rows * c), [&](int64_t, int64_t r0, int64_t r1) {
          for (int64_t r = r0; r < r1; ++r) {
            const T* __restrict__ in = py + r * c;
            const T* __restrict__ g = pdz + r * c;
            T* __restrict__ d = pdy + r * c;
            for (int64_t j = 0; j < c; ++j) {
              const T pre = in[j] * scale[j] + shift[j];
              const T gv = g[j];
              const T gj = pre > T(0) ? gv : T(0);
              d[j] = scale[j] * (gj - pa[j] - (in[j] - mu[j]) * invstd[j] * pb[j]);
            }
          }
        });
      }
      T* pdw = dweight.data_ptr<T>();
      T* pdb = dbias.data_ptr<T>();
      for (int64_t j = 0; j < c; ++j) {
        pdw[j] = static_cast<T>(sums[c + j]);
        pdb[j] = static_cast<T>(sums[j]);
      }
    });
    return {dy, dweight, dbias, Tensor(), Tensor(), Tensor(), Tensor(), Tensor(), Tensor()};
  }
};

void check_input(const torch::Tensor& y, const torch::nn::BatchNorm1dImpl& bn, const char* fn) {
  TORCH_CHECK(y.defined() && y.dim() == 2, fn, ": y must be (R, C), got ",
              y.defined() ? y.sizes() : c10::IntArrayRef{});
  TORCH_CHECK(y.size(1) == bn.options.num_features(), fn, ": y has ", y.size(1),
              " channels but the BatchNorm1d has ", bn.options.num_features());
  TORCH_CHECK(!bn.is_training() || y.size(0) > 1, fn,
              ": training needs more than one row per channel, got ", y.size(0));
}

bool fused_path(const torch::Tensor& y, const torch::nn::BatchNorm1dImpl& bn) {
  return bn.options.affine() && bn.options.track_running_stats() && y.device().is_cpu() &&
         bn.weight.device().is_cpu() && y.is_floating_point() &&
         y.scalar_type() == bn.weight.scalar_type();
}

// BatchNorm1d::forward's running-average factor (it also counts the batch).
double average_factor(torch::nn::BatchNorm1dImpl& bn) {
  if (!bn.is_training()) return 0.0;
  if (bn.num_batches_tracked.defined()) {
    torch::NoGradGuard no_grad;
    bn.num_batches_tracked += 1;
    if (!bn.options.momentum().has_value())
      return 1.0 / bn.num_batches_tracked.item<double>();
  }
  return bn.options.momentum().value_or(0.0);
}

}  // namespace

torch::Tensor batch_norm_relu(const torch::Tensor& y, torch::nn::BatchNorm1dImpl& bn) {
  check_input(y, bn, "batch_norm_relu");
  if (!fused_path(y, bn)) return torch::relu(bn.forward(y));
  const double factor = average_factor(bn);
  return FusedBatchNormRelu::apply(y, bn.weight, bn.bias, bn.running_mean, bn.running_var,
                                   bn.is_training(), factor, bn.options.eps(), int64_t{0});
}

torch::Tensor batch_norm_relu_max(const torch::Tensor& y, torch::nn::BatchNorm1dImpl& bn,
                                  std::int64_t k) {
  check_input(y, bn, "batch_norm_relu_max");
  TORCH_CHECK(k >= 1 && k <= std::numeric_limits<int32_t>::max(),
              "batch_norm_relu_max: k must be in [1, 2^31), got ", k);
  TORCH_CHECK(y.size(0) % k == 0, "batch_norm_relu_max: ", y.size(0),
              " rows are not whole groups of k = ", k);
  if (!fused_path(y, bn))
    return std::get<0>(torch::relu(bn.forward(y)).view({y.size(0) / k, k, y.size(1)}).max(1));
  const double factor = average_factor(bn);
  return FusedBatchNormRelu::apply(y, bn.weight, bn.bias, bn.running_mean, bn.running_var,
                                   bn.is_training(), factor, bn.options.eps(), k);
}

}  // namespace reorient::nn
