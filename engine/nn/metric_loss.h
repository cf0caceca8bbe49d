// The paper's metric-learning objective (Eq. 1): the Euclidean distance between the embeddings of
// two clouds of one object is regressed onto the SO(3) geodesic angle between their orientations,
//   L = mean_i (||z1_i − z2_i||_2 − θ_i)²,   θ_i = d_SO(3)(q1_i, q2_i) ∈ [0, π].
//
// Numerics:
//  * θ is computed as 2·atan2(||v||, |w|) of the relative quaternion (w, v) = conj(q1) ⊗ q2. It
//    equals 2·acos|<q1, q2>| but stays exact for tiny angles (acos of a dot rounded to 1 is blind
//    below ≈5e-4 rad in float32) and needs no clamping. |w| handles the double cover q ≡ −q. Both
//    arguments of atan2 scale by |q1|·|q2|, so unnormalised quaternions give the same angle.
//  * ||·|| has no derivative at 0 (identical embeddings, identical rotations). safe_norm uses the
//    "where trick": it returns the exact norm, and its gradient is 0 at x = 0 instead of NaN
//    (0/0). Away from 0 the gradient is the ordinary x/||x||, bounded by 1 in norm.
//
// Example:
//   torch::Tensor theta = geodesic_angle(q1, q2);   // (B, 4) wxyz each -> (B,)
//   torch::Tensor z1 = encoder(cloud1), z2 = encoder(cloud2);
//   torch::Tensor loss = metric_loss(z1, z2, theta);
//   loss.backward();
#pragma once

#include <torch/torch.h>

#include <cstdint>

namespace reorient::nn {

/// Euclidean norm over `dim` with a finite gradient everywhere (0 at x = 0). Exact value.
torch::Tensor safe_norm(const torch::Tensor& x, std::int64_t dim = -1);

/// Geodesic angle in [0, π] between rotations q1, q2 of shape (..., 4), (w, x, y, z) order,
/// as 2·atan2(||v||, |w|) of conj(q1) ⊗ q2. Throws c10::Error for mismatched shapes, a last axis
/// other than 4, or a zero / non-finite quaternion.
torch::Tensor geodesic_angle(const torch::Tensor& q1, const torch::Tensor& q2);

/// mean((||z1 − z2||_2 − angle)²) for embeddings z1, z2 (B, D) and target angles (B,). Scalar.
/// Finite gradients for identical embeddings, angle 0 and angle π.
torch::Tensor metric_loss(const torch::Tensor& z1, const torch::Tensor& z2,
                          const torch::Tensor& angle);

}  // namespace reorient::nn
