// The teacher's env with the object's pose *estimated* from the cameras (the paper's "teacher
// (estimator)" row): SimVecEnv's teacher layout, and every step the fused current cloud of every
// env (VisionObserver, num_points rows, the valid ones) registered to the object's canonical mesh
// by a PoseTracker per env (engine/perception/pose_estimator.h). With `substitute` the estimate
// replaces the ground-truth object pose fields of the actor's observation (object_pos,
// object_quat, rel_pos, rel_quat; the goal stays ground truth, the critic is untouched);
// without it the actor sees the simulator's pose and the estimates are only recorded (what the
// estimator benchmark measures on a teacher's motion).
//
// A tracker is reset when its env starts an episode. A failed estimate (a fully occluded object)
// keeps the tracker's last pose; with none yet, the actor keeps the simulator's pose for that
// step and the record says so (`substituted` false).
//
// Envs are estimated in parallel on torch's intra-op threads; the global searches serialise
// (PCL draws their samples from std::rand), so estimates are a function of the seed and states.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "engine/jobs/sim_vec_env.h"
#include "engine/perception/pose_estimator.h"
#include "engine/scene/vision_observer.h"

namespace reorient {

/// One estimate of one env at one step, against the ground truth (rig frame).
struct EstimateRecord {
  int env = 0;
  int episode_step = 0;
  bool ok = false;
  bool has_pose = false;     ///< the tracker had a pose (this estimate or a kept one)
  bool substituted = false;  ///< the actor read an estimated pose this step
  perception::EstimateStage stage = perception::EstimateStage::kFailed;
  double rot_err = 0;      ///< rad, full rotation
  double rot_err_sym = 0;  ///< rad, modulo the object's geometric symmetry
  double trans_err = 0;    ///< m
  double fitness = 0, rmse = 0, seconds = 0;
  int points = 0;          ///< observed points after the voxel grid
};

/// Figures over records: {"estimates", "ok_rate", "substituted_rate", "global_rate",
/// "rot_err": {"median", "p90", "within_0.1", "within_0.3"}, "rot_err_sym": {...},
/// "trans_err_mm": {"median", "p90"}, "ms_per_estimate": {"mean", "median", "p90"},
/// "ms_per_tracked_estimate": {...}}. Errors are over the records with a pose (has_pose).
json summarise_estimates(const std::vector<EstimateRecord>& records);

class EstimatorVecEnv : public learn::VecEnv {
 public:
  /// `env.actor_layout` must be "teacher" (ConfigError naming `path`.actor_layout).
  EstimatorVecEnv(const EnvPoolConfig& env, const VisionConfig& vision,
                  const perception::PoseEstimatorConfig& estimator, bool substitute,
                  const std::string& path = "config.env",
                  const std::string& vision_path = "config.vision");
  ~EstimatorVecEnv() override;

  learn::VecEnvSpec spec() const override;
  learn::VecStep reset() override;
  learn::VecStep step(const torch::Tensor& actions) override;
  /// The current state's observations without stepping (trackers continue).
  learn::VecStep observe();

  EnvPool& pool() { return sim_.pool(); }
  /// Every estimate so far, in step then env order.
  const std::vector<EstimateRecord>& records() const { return records_; }
  void clear_records() { records_.clear(); }
  const perception::PoseEstimator& estimator() const { return *estimator_; }
  /// The clouds of the last reset/step (what the trackers registered).
  const VisionBatch& last() const { return last_; }
  /// The valid rows of env e's cloud in the last batch.
  PointCloud observed(int e) const;
  /// Env e's true object pose in the rig frame (the estimates' frame).
  Eigen::Isometry3d truth(int e);
  /// Env e's tracker (its last pose, rig frame).
  const perception::PoseTracker& tracker(int e) const { return trackers_.at(std::size_t(e)); }
  /// The estimator's model points at env e's estimated pose (rig frame; empty without one): what
  /// the dashboard overlays on the observed cloud.
  PointCloud model_at_estimate(int e) const;

 private:
  learn::VecStep finish(learn::VecStep s, const std::vector<bool>& restarted);
  SimVecEnv sim_;
  VisionObserver observer_;
  bool substitute_;
  perception::Symmetry symmetry_;
  std::unique_ptr<perception::PoseEstimator> estimator_;
  std::vector<perception::PoseTracker> trackers_;
  std::vector<EstimateRecord> records_;
  VisionBatch last_;
};

}  // namespace reorient
