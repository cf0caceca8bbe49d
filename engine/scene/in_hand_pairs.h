// Encoder pairs as the paper's policy sees them: a partial cloud of the object resting in the
// simulated hand, fused by the cameras (VisionObserver), against a full cloud sampled from the
// object's mesh at a goal orientation a known geodesic angle away. This is the comparison the
// policy makes every step; near the goal it needs the small angles resolved, so half the pairs
// (by default) are drawn with d_R in [0, small_max] and the rest in (small_max, pi].
//
// Per state the batch also holds a second observation of the same state (another resampling and
// jitter of the fused points: the self-noise of the current embedding) and the goal cloud at the
// object's own orientation (d_R = 0: the floor of ||z_cur - z_goal|| when the policy has
// reached its goal).
//
// States: `states` envs of the task's object, reset at uniformly random orientations, then
// `settle_steps` policy steps of random joint targets U(-r, r)^20 held per env; envs whose object
// fell (or is not touching the hand) at the end are dropped from the batch. Deterministic for
// the seed.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>

#include "engine/scene/vision_observer.h"

namespace reorient {

struct InHandPairsConfig {
  int states = 0;
  int settle_steps = 30;
  double action_range = 0.6;
  double small_fraction = 0.5;  ///< share of pairs with d_R <= small_max
  double small_max = 0.5;       ///< rad
  std::uint64_t seed = 20261218;

  template <class V>
  void visit(V& v) {
    v("states", states, "in-hand states per object, one pair each (0 = off; drops left out)",
      Rule().ge(0).le(65536));
    v("settle_steps", settle_steps, "policy steps of random hand motion before a state",
      Rule().ge(1).le(600));
    v("action_range", action_range, "random actions uniform in [-r, r]", Rule().gt(0).le(1));
    v("small_fraction", small_fraction, "share of pairs with d_R <= small_max",
      Rule().ge(0).le(1));
    v("small_max", small_max, "upper end of the small angles (rad)", Rule().gt(0).le(3.14159));
    v("seed", seed, "seed of the states, the goal angles and the observations");
  }
};

struct InHandPairs {
  torch::Tensor current;    ///< (B, N, 6) the fused in-hand cloud
  torch::Tensor current2;   ///< (B, N, 6) a second observation of the same state
  torch::Tensor goal;       ///< (B, N, 6) sampled from the mesh at the goal orientation
  torch::Tensor goal_same;  ///< (B, N, 6) sampled at the object's own orientation
  torch::Tensor angle;      ///< (B) float64, d_R between the object and the goal (rad)
  torch::Tensor visible;    ///< (B) int32 fused points before resampling
  int dropped = 0;          ///< states left out (object fell or out of contact)
};

/// Pairs of library object `object`. Throws ConfigError (fields under `path`) for an unknown
/// object or an unresolved vision.num_points.
InHandPairs sample_in_hand_pairs(const std::string& object, const InHandPairsConfig& config,
                                 const VisionConfig& vision,
                                 const std::string& path = "config.in_hand");

}  // namespace reorient
