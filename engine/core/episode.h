// The record of one finished episode, the same type from the env that ends it to everything that
// reads it: the simulator's EnvPool, the point-mass reach, PPO's episode window, the evaluation
// protocol (engine/eval/policy_eval.h) and sim.rollout. Set its fields by name.
//
// JSON (checkpoints' episode windows, policy.eval's per-trial outcomes): {"return", "length",
// "successes", "success" (successes > 0), "consecutive_successes", "dropped", "rot_dist",
// "fault"}; "truncated" and "env" are not written (the window never needed them).
#pragma once

#include "engine/core/config.h"

namespace reorient {

struct FinishedEpisode {
  int env = 0;             ///< index of the env in its pool
  double ret = 0;          ///< sum of the episode's rewards
  int length = 0;          ///< policy steps (not reset by successes)
  int successes = 0;       ///< goals reached (the point reach: 1 when it ended on its goal)
  bool dropped = false;    ///< terminated by a fall (the point reach: left the arena)
  bool truncated = false;  ///< time-out or success cap
  bool fault = false;      ///< ended by a numerical fault
  /// Distance from the goal at the episode's last step: d_R (rad) for reorientation, within the
  /// success tolerance when the episode ended on a success; metres for the point reach.
  double rot_dist = 0;
  /// The env's running consecutive-successes metric (IsaacLab's) after the step that ended the
  /// episode; 0 for envs without one.
  double consecutive_successes = 0;

  bool success() const { return successes > 0; }
};

json to_json(const FinishedEpisode& e);
/// Reads what to_json wrote (missing keys keep their defaults; a window written before this
/// record, with "success" but no "successes", reads success as one goal). Throws
/// ConfigError(path, ...) for a value of the wrong type.
FinishedEpisode episode_from_json(const json& j, const std::string& path = "episode");

}  // namespace reorient
