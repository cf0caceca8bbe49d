#include "engine/learn/flow_features.h"

#include <stdexcept>
#include <string>

namespace reorient::learn {
namespace {

std::string shape(const torch::Tensor& t) { return c10::str(t.sizes()); }

}  // namespace

torch::Tensor flow_features(const torch::Tensor& points, const torch::Tensor& mask,
                            const torch::Tensor& transforms) {
  if (points.dim() != 3 || points.size(2) < 3)
    throw std::invalid_argument("flow_features: points must be (E, N, >= 3), got " + shape(points));
  const std::int64_t E = points.size(0), N = points.size(1);
  if (mask.sizes() != torch::IntArrayRef({E, N}))
    throw std::invalid_argument("flow_features: mask must be (" + std::to_string(E) + ", " +
                                std::to_string(N) + "), got " + shape(mask));
  if (transforms.sizes() != torch::IntArrayRef({E, 4, 4}))
    throw std::invalid_argument("flow_features: transforms must be (" + std::to_string(E) +
                                ", 4, 4), got " + shape(transforms));
  const torch::Tensor x = points.slice(2, 0, 3).to(torch::kFloat64);       // (E, N, 3)
  const torch::Tensor T = transforms.to(torch::kFloat64);
  const torch::Tensor R = T.slice(1, 0, 3).slice(2, 0, 3);                  // (E, 3, 3)
  const torch::Tensor t = T.slice(1, 0, 3).select(2, 3);                    // (E, 3)
  const torch::Tensor moved = torch::matmul(x, R.transpose(1, 2)) + t.unsqueeze(1);
  const torch::Tensor flow = moved - x;
  // Centre and scale over the valid rows.
  const torch::Tensor m = mask.to(torch::kFloat64).unsqueeze(2);           // (E, N, 1)
  const torch::Tensor count = m.sum(1).clamp_min(1.0);                      // (E, 1)
  const torch::Tensor mean = (x * m).sum(1) / count;                        // (E, 3)
  const torch::Tensor centred = x - mean.unsqueeze(1);
  const torch::Tensor extent =
      std::get<0>((centred.abs() * m).flatten(1).max(1)).clamp_min(1e-9);   // (E)
  torch::Tensor xyz = centred / extent.view({E, 1, 1});
  const torch::Tensor any = (m.sum({1, 2}) > 0).view({E, 1, 1}).to(torch::kFloat64);
  return torch::cat({xyz * any, flow * any}, 2).to(torch::kFloat32);
}

torch::Tensor current_to_goal(const torch::Tensor& r_c, const torch::Tensor& t_c,
                              const torch::Tensor& r_g, const torch::Tensor& t_g) {
  const std::int64_t E = r_c.size(0);
  const torch::Tensor rc = r_c.to(torch::kFloat64), rg = r_g.to(torch::kFloat64);
  const torch::Tensor tc = t_c.to(torch::kFloat64), tg = t_g.to(torch::kFloat64);
  const torch::Tensor R = torch::matmul(rg, rc.transpose(1, 2));
  const torch::Tensor t = tg - torch::matmul(R, tc.unsqueeze(2)).squeeze(2);
  torch::Tensor T = torch::zeros({E, 4, 4}, torch::kFloat64);
  T.slice(1, 0, 3).slice(2, 0, 3).copy_(R);
  T.slice(1, 0, 3).select(2, 3).copy_(t);
  T.select(1, 3).select(1, 3).fill_(1.0);
  return T;
}

}  // namespace reorient::learn
