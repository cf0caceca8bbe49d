// A goal curriculum for the in-hand task. The paper's goals (IsaacLab's sampler: an orientation
// anywhere, so the object must often turn by more than pi/2) are too hard to learn from scratch
// here: a teacher trained on them for an hour scores about 1/100. Small rotations about the palm
// normal are learnt in minutes, and a policy that turns the object a little is a good start for
// turning it further. So training starts on easy goals and moves on as the policy masters them.
//
// Stages: config.stages lists easier goal distributions (each a TaskConfig goal_sampling /
// goal_axis / goal_angle triple, with the object's reset orientation); after the last listed
// stage comes the task's own goals and reset (the env's task config; the paper's when it keeps
// the defaults "isaaclab"), the final stage.
// Why a stage sets the reset orientation too: a relative goal is drawn at reset from the
// orientation the object is spawned in, and an object spawned anywhere (IsaacLab's reset) falls
// onto the palm and tumbles onto a face: it turns by 0.46 rad on average (up to 0.88) about any
// axis before the policy acts, where an upright cube settles into the palm's slope by 0.17 rad
// the same way every time (tests/sim/reorient_env_test.cpp). Two teacher runs alike in all but
// the reset, on 0.2-0.4 rad goals about the palm normal: 97 % of training episodes reached a goal
// at iteration 650 with the identity reset, 31 % with IsaacLab's. So the easy stages reset the
// object to the identity (the default) and the final stage uses the task's reset.
// Rule: training's periodic evaluation runs on the current stage's goals; when the fraction of
// trials reoriented reaches the stage's `advance_at`, or (with `patience` > 0) when that many
// evaluations in a row at this stage have not beaten the stage's best, the run moves one stage
// on (one per evaluation), and the envs draw their next goals from it. Why patience: a stage can
// plateau below its threshold (the cube's first paper-task run held 55-59 % of 0.2-0.6 rad goals
// about any axis for 600 iterations against a threshold of 70 %), and training on the next,
// wider goals is then worth more than waiting. The stage is saved in the
// policy checkpoint, so a resumed run continues where it was. The run's final evaluation is on
// the final stage's goals whatever stage was reached.
//
// Example:
//   GoalCurriculum cur(cfg.curriculum, cfg.env.task);
//   pool.set_goals(cur.goals());
//   if (cur.observe(tally.success_rate())) pool.set_goals(cur.goals());   // after an evaluation
//   json saved = cur.state();  ...  cur.restore(saved, "policy.pt");
#pragma once

#include <array>
#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/sim/task_config.h"

namespace reorient {

/// What goals are drawn from: TaskConfig's goal_sampling, goal_axis and goal_angle.
struct GoalDistribution {
  GoalSampling sampling = GoalSampling::kIsaacLab;
  GoalAxis axis = GoalAxis::kRandom;
  std::array<double, 2> angle{0.0, 3.14159265358979};
  ResetRotation reset = ResetRotation::kIsaacLab;  ///< the object's orientation at reset

  static GoalDistribution of(const TaskConfig& task);
  void apply_to(TaskConfig* task) const;
  /// {"goal_sampling", "goal_axis", "goal_angle", "object_reset_rotation"} as in a task config.
  json to_json() const;
  bool operator==(const GoalDistribution& o) const {
    return sampling == o.sampling && axis == o.axis && angle == o.angle && reset == o.reset;
  }
};

struct GoalStage {
  GoalSampling goal_sampling = GoalSampling::kRelative;
  GoalAxis goal_axis = GoalAxis::kZ;
  std::array<double, 2> goal_angle{0.2, 0.4};
  ResetRotation object_reset_rotation = ResetRotation::kIdentity;  ///< see the header
  double advance_at = 0.8;  ///< fraction of the evaluation's trials reoriented to move on
  int patience = 0;         ///< evaluations without a new best at this stage that move on (0: off)

  template <class V>
  void visit(V& v) {
    v("goal_sampling", goal_sampling, "goal orientation distribution of this stage");
    v("goal_axis", goal_axis, "relative goals: rotation axis (world; z = palm normal)");
    v("goal_angle", goal_angle, "relative goals: rotation angle range [lo, hi] (rad)",
      Rule().ge(0).le(3.14159265358979));
    v("object_reset_rotation", object_reset_rotation,
      "the object's orientation at reset in this stage (identity: an upright cube lands "
      "upright, so relative goals stay what they say)");
    v("advance_at", advance_at,
      "fraction of the periodic evaluation's trials reoriented that moves training on",
      Rule().gt(0).le(1));
    v("patience", patience,
      "evaluations in a row without a new best at this stage that also move training on "
      "(0: only advance_at)",
      Rule().ge(0).le(1000));
  }
  void validate(const std::string& path) const;
};

struct GoalCurriculumConfig {
  std::vector<GoalStage> stages;  ///< empty: the task's own goals from the start

  template <class V>
  void visit(V& v) {
    v("stages", stages,
      "easier goal distributions trained on first, in order; the task's own goals come last "
      "(empty: no curriculum)",
      Rule().max_size(32));
  }
};

class GoalCurriculum {
 public:
  /// `task`'s goals are the final stage.
  GoalCurriculum(GoalCurriculumConfig config, const TaskConfig& task);

  bool enabled() const { return !config_.stages.empty(); }
  int stage() const { return stage_; }  ///< 0 .. final_stage()
  int final_stage() const { return static_cast<int>(config_.stages.size()); }
  bool at_final() const { return stage_ == final_stage(); }
  GoalDistribution goals() const { return goals_of(stage_); }
  GoalDistribution goals_of(int stage) const;
  /// The advance threshold of the current stage (none at the final stage: 0).
  double advance_at() const;

  /// The success rate of an evaluation on the current stage's goals: moves one stage on when it
  /// reaches advance_at() or the stage's patience runs out (never past the final stage).
  /// Returns whether it moved.
  bool observe(double success_rate);
  /// Why the last observe() moved on: "threshold" or "patience" (empty when it did not).
  const std::string& reason() const { return reason_; }

  /// {"stage", "stage_best", "since_best", "stages": [the goal distributions]} for checkpoints.
  json state() const;
  /// Restores state(); RunError naming `source` when its stages are not this config's.
  void restore(const json& state, const std::string& source);

 private:
  GoalCurriculumConfig config_;
  GoalDistribution final_;
  int stage_ = 0;
  double stage_best_ = -1;  ///< best success rate seen at this stage (-1: none yet)
  int since_best_ = 0;      ///< evaluations since it
  std::string reason_;
};

}  // namespace reorient
