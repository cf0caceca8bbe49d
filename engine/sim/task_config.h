// Configuration of the in-hand reorientation task (IsaacLab Isaac-Repose-Cube-Shadow-Direct-v0's
// numbers as defaults) and of its domain randomisation. Plain structs with one `visit` (engine/core/config.h).
#pragma once

#include <array>
#include <string>

#include "engine/core/config.h"

namespace reorient {

/// Goal orientation distribution (TaskConfig::goal_sampling).
enum class GoalSampling { kIsaacLab, kUniform, kRelative };
REORIENT_ENUM_NAMES(GoalSampling, {GoalSampling::kIsaacLab, "isaaclab"},
                    {GoalSampling::kUniform, "uniform"}, {GoalSampling::kRelative, "relative"})

/// Rotation axis of relative goals (world frame; z = palm normal).
enum class GoalAxis { kRandom, kX, kY, kZ };
REORIENT_ENUM_NAMES(GoalAxis, {GoalAxis::kRandom, "random"}, {GoalAxis::kX, "x"},
                    {GoalAxis::kY, "y"}, {GoalAxis::kZ, "z"})

/// Object orientation at reset (TaskConfig::object_reset_rotation).
enum class ResetRotation { kIsaacLab, kUniform, kIdentity };
REORIENT_ENUM_NAMES(ResetRotation, {ResetRotation::kIsaacLab, "isaaclab"},
                    {ResetRotation::kUniform, "uniform"}, {ResetRotation::kIdentity, "identity"})

/// Domain randomisation. Ranges are [lo, hi]; {1, 1} (or 0 noise) disables a term.
/// Object scale and mass are drawn once per environment (they change the collision shape);
/// friction, gains and the noise biases are drawn at every reset.
struct RandomizationConfig {
  std::array<double, 2> object_scale{1.0, 1.0};       ///< uniform factor
  std::array<double, 2> object_mass_scale{1.0, 1.0};  ///< uniform factor
  /// Uniform factor on TaskConfig::friction (the paper's U(0.7, 1.3) with the default friction
  /// 1.0 is IsaacLab's absolute range).
  std::array<double, 2> friction{1.0, 1.0};
  std::array<double, 2> stiffness_scale{1.0, 1.0};    ///< log-uniform factor per joint
  std::array<double, 2> damping_scale{1.0, 1.0};      ///< log-uniform factor per joint
  double action_noise_std = 0.0;  ///< Gaussian per step, added to the [-1, 1] action
  double action_bias_std = 0.0;   ///< Gaussian per episode
  double obs_noise_std = 0.0;     ///< Gaussian per step on the actor observations
  double obs_bias_std = 0.0;      ///< Gaussian per episode

  template <class V>
  void visit(V& v) {
    v("object_scale", object_scale, "object scale factor range", Rule().gt(0));
    v("object_mass_scale", object_mass_scale, "object mass factor range", Rule().gt(0));
    v("friction", friction, "friction factor range (hand and object; times task.friction)",
      Rule().ge(0));
    v("stiffness_scale", stiffness_scale, "joint stiffness factor range (log-uniform)",
      Rule().gt(0));
    v("damping_scale", damping_scale, "joint damping factor range (log-uniform)", Rule().gt(0));
    v("action_noise_std", action_noise_std, "per-step action noise std", Rule().ge(0));
    v("action_bias_std", action_bias_std, "per-episode action bias std", Rule().ge(0));
    v("obs_noise_std", obs_noise_std, "per-step observation noise std", Rule().ge(0));
    v("obs_bias_std", obs_bias_std, "per-episode observation bias std", Rule().ge(0));
  }
  void validate(const std::string& path) const;
};

/// The paper's randomisation preset (IsaacLab OpenAI cfg ranges: friction U(0.7, 1.3),
/// stiffness x logU(0.75, 1.5), damping x logU(0.3, 3), mass x U(0.5, 1.5), scale x U(0.95, 1.05),
/// action noise 0.05 + bias 0.015, observation noise 0.002 + bias 0.0001).
RandomizationConfig paper_randomization();

struct TaskConfig {
  std::string object = "rubiks_cube";  ///< library object (engine/assets/objects.h)
  double dt = 1.0 / 120.0;             ///< physics step (s)
  int decimation = 2;                  ///< physics steps per policy step
  int episode_length = 600;            ///< policy steps before time-out
  double act_moving_average = 1.0;     ///< alpha of the target moving average
  double reset_position_noise = 0.01;  ///< m
  double reset_dof_pos_noise = 0.2;
  double reset_dof_vel_noise = 0.0;
  double dist_reward_scale = -10.0;
  double rot_reward_scale = 1.0;
  double rot_eps = 0.1;
  double action_penalty_scale = -0.0002;
  double reach_goal_bonus = 250.0;
  double fall_penalty = 0.0;
  double fall_dist = 0.24;          ///< m from p_ref
  double success_tolerance = 0.1;   ///< rad (beta)
  int max_consecutive_success = 5;  ///< done at this many successes (0 = never)
  double av_factor = 0.1;           ///< running average of the consecutive-successes metric
  double vel_obs_scale = 0.2;
  double force_torque_obs_scale = 10.0;
  /// "isaaclab" (Rx(pi u) Ry(pi u)) | "uniform" (on SO(3)) | "relative": R(axis, theta) applied
  /// (in the world frame) to the object's orientation when the goal is drawn (at reset: its spawn
  /// orientation; after a success: where it is then), theta ~ U(goal_angle), axis per goal_axis.
  GoalSampling goal_sampling = GoalSampling::kIsaacLab;
  GoalAxis goal_axis = GoalAxis::kRandom;  ///< "relative": "random" | "x" | "y" | "z" (world)
  std::array<double, 2> goal_angle{0.0, 3.14159265358979};  ///< "relative": theta range (rad)
  ResetRotation object_reset_rotation = ResetRotation::kIsaacLab;  ///< isaaclab|uniform|identity
  std::array<double, 3> object_default_pos{0.0, -0.39, 0.6};  ///< m, env frame
  /// Height of the spawn point above the palm's surface point under it (m): the hand is placed
  /// so. 0.07 drops the 57 mm cube ~4 cm onto the palm, as IsaacLab (spawn 4 cm above p_ref).
  double spawn_height = 0.07;
  double palm_roll = 0.0;       ///< rad about the hand's long axis (0: palm up)
  int solver_iterations = 20;   ///< Bullet solver iterations (the multibody chain needs ~20)
  double friction = 1.0;        ///< hand and object (Bullet multiplies the two: 1.0 -> 1.0)
  RandomizationConfig randomization;

  template <class V>
  void visit(V& v) {
    v("object", object, "library object name", Rule().non_empty());
    v("dt", dt, "physics time step (s)", Rule().gt(0).le(0.05));
    v("decimation", decimation, "physics steps per policy step", Rule().ge(1));
    v("episode_length", episode_length, "policy steps per episode", Rule().ge(1));
    v("act_moving_average", act_moving_average, "target moving-average alpha",
      Rule().gt(0).le(1));
    v("reset_position_noise", reset_position_noise, "object position noise (m)", Rule().ge(0));
    v("reset_dof_pos_noise", reset_dof_pos_noise, "joint position noise", Rule().ge(0));
    v("reset_dof_vel_noise", reset_dof_vel_noise, "joint velocity noise", Rule().ge(0));
    v("dist_reward_scale", dist_reward_scale, "weight of ||p - p_ref||");
    v("rot_reward_scale", rot_reward_scale, "weight of 1/(d_R + eps)");
    v("rot_eps", rot_eps, "eps of the rotation reward", Rule().gt(0));
    v("action_penalty_scale", action_penalty_scale, "weight of ||a||^2");
    v("reach_goal_bonus", reach_goal_bonus, "bonus on success");
    v("fall_penalty", fall_penalty, "reward added on a fall");
    v("fall_dist", fall_dist, "termination distance from p_ref (m)", Rule().gt(0));
    v("success_tolerance", success_tolerance, "success angle (rad)", Rule().gt(0));
    v("max_consecutive_success", max_consecutive_success, "successes ending an episode (0: off)",
      Rule().ge(0));
    v("av_factor", av_factor, "running-average factor of consecutive_successes",
      Rule().gt(0).le(1));
    v("vel_obs_scale", vel_obs_scale, "scale of velocities in observations", Rule().gt(0));
    v("force_torque_obs_scale", force_torque_obs_scale, "scale of fingertip wrenches",
      Rule().gt(0));
    v("goal_sampling", goal_sampling, "goal orientation distribution");
    v("goal_axis", goal_axis,
      "relative goals: rotation axis (world; z = palm normal), random sign; random = uniform");
    v("goal_angle", goal_angle, "relative goals: rotation angle range [lo, hi] (rad)",
      Rule().ge(0).le(3.14159265358979));
    v("object_reset_rotation", object_reset_rotation, "object orientation at reset");
    v("object_default_pos", object_default_pos, "object spawn position (m)");
    v("spawn_height", spawn_height, "spawn point height above the palm surface (m)",
      Rule().gt(0).le(0.5));
    v("palm_roll", palm_roll, "hand roll about its long axis (rad)");
    v("solver_iterations", solver_iterations, "Bullet solver iterations", Rule().ge(1).le(200));
    v("friction", friction, "friction coefficient", Rule().ge(0));
    v("randomization", randomization, "domain randomisation");
  }
  void validate(const std::string& path) const;
};

}  // namespace reorient
