// Helpers shared by the simulator tests (tests/sim/*_test.cpp).
#pragma once

#include <vector>

#include "engine/sim/reorient_env.h"

namespace reorient::sim_test {

/// Actions that hold every actuated joint at 0 (the neutral, open hand).
inline std::vector<float> hold_zero(const ReorientTask& task) {
  std::vector<float> a(task.num_actions());
  for (int i = 0; i < task.num_actions(); ++i) {
    const double lo = task.action_lower()[i], hi = task.action_upper()[i];
    a[i] = float(2 * (0 - lo) / (hi - lo) - 1);
  }
  return a;
}

/// The default task without reset noise, with the object upright and no goal resets (a
/// success tolerance nothing reaches, no success cap).
inline TaskConfig resting_config() {
  TaskConfig c;
  c.reset_dof_pos_noise = 0;
  c.reset_position_noise = 0;
  c.object_reset_rotation = ResetRotation::kIdentity;
  c.max_consecutive_success = 0;
  c.success_tolerance = 1e-6;
  return c;
}

}  // namespace reorient::sim_test
