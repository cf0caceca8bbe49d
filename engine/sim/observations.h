// Observation layouts, each defined once by its named parts. All positions, orientations and
// velocities are in the hand frame (the palm frame at zero joint angles, fixed in the world);
// quaternions are (w, x, y, z) with w >= 0 (engine/geometry/so3.h).
//
//   proprio 133: joint_pos 24 (scaled to [-1, 1]), joint_vel 24 (x vel_obs_scale),
//                tip_pos 15, tip_quat 20, tip_vel 30 (linear, angular x vel_obs_scale),
//                actions 20 (previous actions)
//   teacher 154: proprio + object_pos 3, object_quat 4, goal_pos 3, goal_quat 4,
//                rel_pos 3 (object - goal, in the goal frame), rel_quat 4 (q_obj * q_goal^-1)
//   critic  190: joint_pos, joint_vel, object_pos, object_quat, object_linvel 3,
//                object_angvel 3 (x vel_obs_scale), goal_pos, goal_quat, rel_quat, tip_pos,
//                tip_quat, tip_vel, tip_wrench 30 (x force_torque_obs_scale), actions, rel_pos
#pragma once

#include <string>
#include <vector>

namespace reorient {

enum class ObsPart {
  kJointPos, kJointVel, kTipPos, kTipQuat, kTipVel, kActions, kObjectPos, kObjectQuat,
  kObjectLinVel, kObjectAngVel, kGoalPos, kGoalQuat, kRelPos, kRelQuat, kTipWrench
};

/// Name and size of a part ("joint_pos", 24).
const char* obs_part_name(ObsPart part);
int obs_part_size(ObsPart part);

struct ObsLayout {
  std::string name;
  std::vector<ObsPart> parts;
  int size() const;
  /// Offset of a part; throws std::invalid_argument when the layout lacks it.
  int offset(ObsPart part) const;
};

const ObsLayout& proprio_layout();
const ObsLayout& teacher_layout();
const ObsLayout& critic_layout();
/// By name ("proprio", "teacher", "critic"); throws std::invalid_argument listing the names.
const ObsLayout& obs_layout(const std::string& name);

/// Every part's values for one env at one step (filled by the task, engine/sim/reorient_env.h).
struct ObsParts {
  float data[24 + 24 + 15 + 20 + 30 + 20 + 3 + 4 + 3 + 3 + 3 + 4 + 3 + 4 + 30];
  float* part(ObsPart p);
  const float* part(ObsPart p) const;
};

/// Writes the layout's parts into out (layout.size() floats).
void write_observation(const ObsLayout& layout, const ObsParts& parts, float* out);

}  // namespace reorient
