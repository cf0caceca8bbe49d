// The vectorised-environment interface PPO and the policy jobs talk to (RSL-RL's VecEnv, in
// C++). Every tensor is float32 on the CPU unless stated; E = number of environments.
//
// Episodes end in two ways, kept apart because they bootstrap differently:
//   terminated: a true end (object dropped): the return stops here.
//   truncated:  a time-out (or the success cap): PPO bootstraps with the value of the state the
//               action was taken from, as RSL-RL does (reward += gamma * V(s) * truncated).
// Environments reset themselves on either; the observation returned for such an env is the
// first of its new episode.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/episode.h"

namespace reorient::learn {

struct VecEnvSpec {
  int num_envs = 0;
  int num_actions = 0;   ///< actions are in [-1, 1]
  int actor_dim = 0;     ///< actor observation width
  int critic_dim = 0;    ///< privileged critic observation width (= actor_dim if symmetric)
  std::string actor_layout;   ///< name of the actor layout ("teacher", "proprio", ...)
  std::string critic_layout;
};

/// What the point-cloud policies see (vision envs, engine/scene/vision_observer.h; undefined
/// tensors for the others). N rows per cloud, world (rig) frame.
struct CloudObs {
  torch::Tensor current;           ///< (E, N, 6) xyz rgb; padding rows repeat visible points
  torch::Tensor current_mask;      ///< (E, N) uint8, 1 = a sensed point
  torch::Tensor current_centroid;  ///< (E, 3) of the valid rows, before normalisation
  torch::Tensor goal;              ///< (E, N, 6) sampled from the canonical mesh at the goal
  torch::Tensor goal_centroid;     ///< (E, 3)
  torch::Tensor goal_version;      ///< (E) int64: changes exactly when env e's goal cloud does
  bool defined() const { return current.defined(); }
};

struct VecStep {
  torch::Tensor actor_obs;   ///< (E, actor_dim)
  torch::Tensor critic_obs;  ///< (E, critic_dim)
  torch::Tensor reward;      ///< (E) reward of the step just taken (zeros after reset())
  torch::Tensor terminated;  ///< (E) bool
  torch::Tensor truncated;   ///< (E) bool
  /// Episodes that ended in this step, one per ended episode, in ascending env order (the
  /// order of the done flags).
  std::vector<FinishedEpisode> finished;
  CloudObs clouds;  ///< vision envs only
};

class VecEnv {
 public:
  virtual ~VecEnv() = default;
  virtual VecEnvSpec spec() const = 0;
  /// Resets every env (seeded by construction) and returns the first observations.
  virtual VecStep reset() = 0;
  /// actions (E, num_actions) in [-1, 1] (clipped by the env).
  virtual VecStep step(const torch::Tensor& actions) = 0;
};

}  // namespace reorient::learn
