// The per-point input of the flow PointNet++ baseline (the paper's appendix "Flow PointNet++",
// after HACMan): for each row of the fused current cloud, its position centred and scaled per
// env, and the metric displacement that the current-to-goal rigid transform gives it.
//
//   T = G C^-1 (C the object's current pose, G its goal pose; world frame, 4x4)
//   x_goal = T x = R_g R_c^T (x - t_c) + t_g;   flow = x_goal - x   (metres, not normalised)
//   xyz'   = (x - mean) / max |x - mean|_inf   over the env's valid rows (HACMan's normalize_pcd)
//
// The sim-state variant passes the simulator's C, the registration variant the estimator's
// (engine/perception/pose_estimator.h): the same features, the same actor. Rows with mask 0
// (padding, which repeats visible points) are transformed like the others but do not enter the
// mean and scale; an env with no valid row gets all-zero features.
#pragma once

#include <torch/torch.h>

namespace reorient::learn {

/// points (E, N, >= 3) float32 (xyz first, world frame); mask (E, N) uint8 or bool;
/// transforms (E, 4, 4) float32 or float64 (current -> goal). Returns (E, N, 6) float32:
/// normalised xyz, then the metric flow. Throws std::invalid_argument on mismatched shapes.
torch::Tensor flow_features(const torch::Tensor& points, const torch::Tensor& mask,
                            const torch::Tensor& transforms);

/// T = G C^-1 for poses given as rotations (E, 3, 3) and translations (E, 3) of the current (c)
/// and goal (g) object poses. Returns (E, 4, 4) float64.
torch::Tensor current_to_goal(const torch::Tensor& r_c, const torch::Tensor& t_c,
                              const torch::Tensor& r_g, const torch::Tensor& t_g);

}  // namespace reorient::learn
