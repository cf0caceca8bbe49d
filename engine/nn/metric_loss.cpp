#include "engine/nn/metric_loss.h"

namespace reorient::nn {

torch::Tensor safe_norm(const torch::Tensor& x, std::int64_t dim) {
  const torch::Tensor sq = x.pow(2).sum(dim);
  const torch::Tensor positive = sq > 0;
  // sqrt is evaluated only on a strictly positive argument (1 where sq == 0), and torch::where
  // routes no gradient to the branch it does not select, so d/dx is 0 at x = 0, never 0/0.
  const torch::Tensor root = torch::where(positive, sq, torch::ones_like(sq)).sqrt();
  return torch::where(positive, root, torch::zeros_like(sq));
}

torch::Tensor geodesic_angle(const torch::Tensor& q1, const torch::Tensor& q2) {
  TORCH_CHECK(q1.defined() && q2.defined(), "geodesic_angle: undefined quaternion tensor");
  TORCH_CHECK(q1.dim() >= 1 && q1.size(-1) == 4, "geodesic_angle: q1 must be (..., 4) wxyz, got ",
              q1.sizes());
  TORCH_CHECK(q1.sizes() == q2.sizes(), "geodesic_angle: q1 ", q1.sizes(), " and q2 ", q2.sizes(),
              " differ in shape");
  TORCH_CHECK(q1.is_floating_point() && q2.scalar_type() == q1.scalar_type(),
              "geodesic_angle: q1 and q2 must share one floating dtype");
  if (q1.numel() > 0) {
    const torch::Tensor n1 = q1.detach().pow(2).sum(-1);
    const torch::Tensor n2 = q2.detach().pow(2).sum(-1);
    TORCH_CHECK(torch::isfinite(n1).all().item<bool>() && torch::isfinite(n2).all().item<bool>(),
                "geodesic_angle: non-finite quaternion");
    TORCH_CHECK((n1 > 0).all().item<bool>() && (n2 > 0).all().item<bool>(),
                "geodesic_angle: zero quaternion");
  }
  const torch::Tensor w1 = q1.select(-1, 0);
  const torch::Tensor w2 = q2.select(-1, 0);
  const torch::Tensor v1 = q1.narrow(-1, 1, 3);
  const torch::Tensor v2 = q2.narrow(-1, 1, 3);
  // conj(q1) ⊗ q2 = (w1·w2 + v1·v2,  w1·v2 − w2·v1 − v1 × v2).
  const torch::Tensor w = w1 * w2 + (v1 * v2).sum(-1);
  const torch::Tensor v =
      w1.unsqueeze(-1) * v2 - w2.unsqueeze(-1) * v1 - torch::linalg_cross(v1, v2, -1);
  return 2 * torch::atan2(safe_norm(v, -1), w.abs());
}

torch::Tensor metric_loss(const torch::Tensor& z1, const torch::Tensor& z2,
                          const torch::Tensor& angle) {
  TORCH_CHECK(z1.defined() && z2.defined() && angle.defined(), "metric_loss: undefined input");
  TORCH_CHECK(z1.dim() == 2, "metric_loss: embeddings must be (B, D), got ", z1.sizes());
  TORCH_CHECK(z1.sizes() == z2.sizes(), "metric_loss: z1 ", z1.sizes(), " and z2 ", z2.sizes(),
              " differ in shape");
  TORCH_CHECK(angle.dim() == 1 && angle.size(0) == z1.size(0),
              "metric_loss: angle must be (B,) with B = ", z1.size(0), ", got ", angle.sizes());
  TORCH_CHECK(z1.size(0) > 0, "metric_loss: empty batch");
  const torch::Tensor distance = safe_norm(z1 - z2, -1);
  return (distance - angle.to(distance.scalar_type())).pow(2).mean();
}

}  // namespace reorient::nn
