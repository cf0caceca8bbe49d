// The in-hand reorientation task (IsaacLab Isaac-Repose-Cube-Shadow-Direct-v0) on one
// environment. ReorientTask is the immutable model (hand, object shape, config, frames); EnvData
// the mutable per-env state (Bullet world, targets, goal, counters, RNG). Step semantics:
//
//   action a in [-1, 1]^20 (+ noise) -> target = lo + (a + 1)/2 (hi - lo) over the actuated
//   joints' limits; target = alpha target + (1 - alpha) prev; clamp; `decimation` physics steps.
//   d = ||p - p_ref||, d_R = geodesic(q_obj, q_goal);
//   reward = dist_scale d + rot_scale / (d_R + rot_eps) + action_scale ||a||^2
//            + bonus [d_R <= beta] + fall_penalty [d >= fall_dist];
//   on success: goal re-sampled ("relative" goals: from the object's orientation then),
//   successes += 1, the time-out counter restarts (with a success cap);
//   terminated = d >= fall_dist; truncated = steps >= episode_length or successes >= cap.
// Reset: object at the default position + U(-noise, noise)^3, orientation per config; hand at
// default + IsaacLab's joint noise (clamped to the limits, distal joints equal to J2).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "engine/assets/shadow_hand.h"
#include "engine/core/rng.h"
#include "engine/sim/hand_world.h"
#include "engine/sim/observations.h"
#include "engine/sim/goal_curriculum.h"
#include "engine/sim/task_config.h"

namespace reorient {

class ReorientTask {
 public:
  /// Throws ConfigError (via validate) or std::invalid_argument for an unknown object.
  explicit ReorientTask(const TaskConfig& config);

  const TaskConfig& config() const { return config_; }
  const HandModel& hand() const { return hand_; }
  const ObjectShape& object_shape() const { return object_shape_; }
  const Eigen::Isometry3d& hand_base() const { return base_; }   ///< forearm pose (world)
  const Eigen::Isometry3d& hand_frame() const { return frame_; }  ///< observation frame (world)
  const Eigen::Vector3d& default_object_pos() const { return p_default_; }
  const Eigen::Vector3d& p_ref() const { return p_ref_; }
  const Eigen::VectorXd& action_lower() const { return act_lo_; }  ///< (20) rad
  const Eigen::VectorXd& action_upper() const { return act_hi_; }  ///< (20) rad
  int num_actions() const { return hand_.num_actuated(); }

  /// Reward terms on a given state (pure; used by step and by tests).
  struct RewardTerms {
    double goal_dist = 0, rot_dist = 0, reward = 0;
    bool success = false, fell = false;
  };
  RewardTerms reward(const Eigen::Vector3d& p, const Eigen::Quaterniond& q_obj,
                     const Eigen::Quaterniond& q_goal, const Eigen::VectorXf& action) const;
  /// A goal orientation; `current` (the object's orientation now) is what "relative" goals
  /// rotate from.
  Eigen::Quaterniond sample_goal(Rng& rng,
                                 const Eigen::Quaterniond& current = Eigen::Quaterniond::Identity()) const;
  /// The one part of the model that may change during training (a goal curriculum,
  /// goal_curriculum.h): what the next goals are drawn from. Validated like the config.
  void set_goals(const GoalDistribution& goals);

 private:
  TaskConfig config_;
  const HandModel& hand_;
  ObjectShape object_shape_;
  Eigen::Isometry3d base_, frame_;
  Eigen::Vector3d p_default_, p_ref_;
  Eigen::VectorXd act_lo_, act_hi_;
};

/// The teacher layout's object-pose fields (object_pos, object_quat, rel_pos, rel_quat) computed
/// as EnvData::observe does, from `object` (a world pose, e.g. an estimate: the registration
/// baselines) instead of the simulator's; written into `teacher_row` (teacher_layout().size()
/// floats). Every other field, the goal's included, is left as it is.
void write_object_pose_fields(const ReorientTask& task, const Eigen::Quaterniond& goal,
                              const Eigen::Isometry3d& object, float* teacher_row);

struct StepInfo {
  double reward = 0;
  double goal_dist = 0, rot_dist = 0;
  bool success = false;     ///< reached the goal this step (goal re-sampled)
  bool terminated = false;  ///< fell
  bool truncated = false;   ///< time-out or success cap
  int successes = 0;        ///< successes in the episode (before an auto-reset)
  int episode_steps = 0;    ///< policy steps since the episode began
};

class EnvData {
 public:
  /// Builds the env's world; draws the per-env randomisation (object scale, mass) from `seed`.
  EnvData(const ReorientTask& task, std::uint64_t seed);

  HandWorld& world() { return *world_; }
  const HandWorld& world() const { return *world_; }
  Rng& rng() { return rng_; }
  const Eigen::Quaterniond& goal() const { return goal_; }
  void set_goal(const Eigen::Quaterniond& q) { goal_ = q.normalized(); }
  const Eigen::VectorXd& targets() const { return cur_targets_; }  ///< (24) rad
  int episode_steps() const { return episode_steps_; }
  int successes() const { return successes_; }
  const Eigen::VectorXf& last_actions() const { return actions_; }
  double object_scale() const { return object_scale_; }

  /// New episode: reset noise, a new goal, per-episode randomisation.
  void reset(const ReorientTask& task);
  /// One policy step (action: 20 floats). Does not reset; the caller (or step_auto) does.
  StepInfo step(const ReorientTask& task, const float* action);
  /// step, then reset when terminated or truncated.
  StepInfo step_auto(const ReorientTask& task, const float* action);

  /// Observation parts for the current state (actor noise applied when `noisy`).
  void observe(const ReorientTask& task, ObsParts* parts, bool noisy) const;
  /// The actor noise alone (per-episode bias + per-step Gaussian over the teacher parts), so a
  /// caller can write the clean critic layout and the noisy actor layout from one observe.
  void add_actor_noise(const ReorientTask& task, ObsParts* parts) const;
  /// Writes one layout (layout.size() floats).
  void observe(const ReorientTask& task, const ObsLayout& layout, float* out, bool noisy) const;

  /// What the renderer draws: 24 link frames, the object pose, the goal orientation (world).
  struct Poses {
    std::vector<Eigen::Isometry3d> links;
    Eigen::Isometry3d object;
    Eigen::Quaterniond goal;
  };
  Poses poses() const;

 private:
  std::unique_ptr<HandWorld> world_;
  Rng rng_;
  Eigen::VectorXd prev_targets_, cur_targets_;
  Eigen::VectorXf actions_;
  Eigen::VectorXf action_bias_;
  Eigen::VectorXf obs_bias_;  ///< over the teacher layout's size
  mutable Rng obs_rng_;
  Eigen::Quaterniond goal_ = Eigen::Quaterniond::Identity();
  int episode_steps_ = 0;
  int successes_ = 0;
  double object_scale_ = 1.0;
  // Buffers of step, reset and observe, reused so that a policy step allocates nothing (hence an
  // env is observed from one thread at a time, as EnvPool does).
  mutable Eigen::VectorXd q_, qd_;
  mutable std::vector<Eigen::Isometry3d> link_poses_;
  mutable std::vector<Eigen::Vector3d> link_lin_, link_ang_;
  mutable std::vector<Eigen::Matrix<double, 6, 1>> tip_wrenches_;
};

}  // namespace reorient
