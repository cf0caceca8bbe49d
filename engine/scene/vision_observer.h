// What the paper's point-cloud policies see of every env of a pool, each policy step: the three
// cameras' object points fused into one partial cloud (by the EGL renderer or by the CPU point
// sensor, engine/scene/point_sensor.h), resampled to N rows with the validity mask, jittered
// and shuffled (engine/render/observation.h's layout); the goal cloud, N points sampled from the
// object's canonical textured mesh at the goal orientation, drawn once per goal and kept until
// the env's goal changes; and both clouds' centroids before normalisation.
//
// Frame: the rig's world. The simulator's poses are shifted so that the task's in-hand point
// p_ref sits at rig.target (as dataset.render's in-hand scenes are), so rendered datasets and
// the policy's clouds share one frame; the goal cloud is placed at rig.target.
//
// Determinism: env e draws its resampling, jitter and shuffling from Rng(seed).split(2e) and
// its goal clouds from Rng(seed).split(2e + 1), whatever thread senses it; the point sensor's
// samples are fixed at construction. So a batch is a function of the seed and the sim states,
// at any thread count (envs are sensed in parallel on torch's intra-op threads).
#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/rng.h"
#include "engine/render/camera.h"
#include "engine/sim/reorient_env.h"

namespace reorient {

/// The sensor back-end.
enum class SensorKind { kPoints, kRender };
REORIENT_ENUM_NAMES(SensorKind, {SensorKind::kPoints, "points"}, {SensorKind::kRender, "render"})

struct VisionConfig {
  /// "points": the CPU point sensor (no GPU needed); "render": the EGL rasteriser (reference).
  SensorKind sensor = SensorKind::kPoints;
  render::CameraRigConfig rig;
  int num_points = 0;  ///< rows of each cloud; 0 = the encoder's num_points
  double jitter_sigma = 0.002;
  double jitter_clip = 0.005;
  bool shuffle = true;
  double point_spacing_m = 0.0012;       ///< points sensor: object surface sample spacing
  double hand_point_spacing_m = 0.0024;  ///< points sensor: hand surface sample spacing
  int hand_depth_cell = 2;               ///< points sensor: hand depth kept per cell of N x N px

  template <class V>
  void visit(V& v) {
    v("sensor", sensor, "\"points\" (CPU point sensor) or \"render\" (EGL rasteriser)");
    v("rig", rig, "the three RGB-D cameras (they look at rig.target = the in-hand point)");
    v("num_points", num_points, "rows of the current and goal clouds (0 = the encoder's)",
      Rule().ge(0).le(65536));
    v("jitter_sigma", jitter_sigma, "std of the point jitter (m), 0 = none", Rule().ge(0));
    v("jitter_clip", jitter_clip, "clip of each jitter component (m), <= 0 = none");
    v("shuffle", shuffle, "shuffle the visible points");
    v("point_spacing_m", point_spacing_m,
      "points sensor: spacing of the surface samples (m); under half the pixel footprint",
      Rule().gt(0.0001).le(0.01));
    v("hand_point_spacing_m", hand_point_spacing_m,
      "points sensor: spacing of the hand's surface samples (m), which only hide the object; "
      "they need to cover each hand depth cell",
      Rule().gt(0.0001).le(0.01));
    v("hand_depth_cell", hand_depth_cell,
      "points sensor: the hand's nearest depth is kept per cell of this many pixels square (1 = "
      "per pixel; with hand_point_spacing_m = point_spacing_m the exact sensor)",
      Rule().ge(1).le(4));
  }
};

/// One batch of observations, E envs, N rows.
struct VisionBatch {
  torch::Tensor current;           ///< (E, N, 6) float32 xyz rgb; padding repeats visible rows
  torch::Tensor current_mask;      ///< (E, N) uint8, 1 = a sensed point
  torch::Tensor current_centroid;  ///< (E, 3) of the valid rows (0 when nothing is visible)
  torch::Tensor goal;              ///< (E, N, 6) float32
  torch::Tensor goal_centroid;     ///< (E, 3)
  torch::Tensor goal_version;      ///< (E) int64: changes exactly when env e's goal cloud does
  torch::Tensor visible;           ///< (E) int32: sensed points before resampling
};

/// Accumulated seconds (wall, of the calling thread).
struct VisionTimers {
  double sensor = 0;    ///< rendering or point sensing + fusion
  double resample = 0;  ///< resampling, jitter, shuffle, tensors
  double goal = 0;      ///< goal clouds drawn (once per goal)
  long batches = 0, goals_drawn = 0;
};

class VisionObserver {
 public:
  /// For `num_envs` envs of `task`. Throws ConfigError naming fields under `path` (num_points
  /// must be resolved, > 0), RunError when the render sensor has no EGL.
  VisionObserver(const ReorientTask& task, int num_envs, const VisionConfig& config,
                 std::uint64_t seed, const std::string& path = "config.vision");
  ~VisionObserver();
  VisionObserver(const VisionObserver&) = delete;
  VisionObserver& operator=(const VisionObserver&) = delete;

  /// The observation of every env (envs.size() == num_envs).
  VisionBatch observe(const std::vector<const EnvData*>& envs);
  /// The fused object points of every env as the sensor gives them (before resampling; rig
  /// frame): what observe() resamples. For tests and benchmarks.
  std::vector<PointCloud> fused(const std::vector<const EnvData*>& envs);

  const VisionConfig& config() const { return config_; }
  const std::vector<render::Camera>& cameras() const { return cameras_; }
  /// The simulator -> rig frame shift.
  const Eigen::Isometry3f& shift() const { return shift_; }
  /// "points sensor, 13 532 object + 41 020 hand samples" / "render: EGL ...".
  std::string description() const;
  VisionTimers timers() const { return timers_; }
  void reset_timers() { timers_ = {}; }

 private:
  struct Sensor;
  std::vector<PointCloud> sense(const std::vector<const EnvData*>& envs,
                                const std::vector<EnvData::Poses>& poses);
  VisionConfig config_;
  std::vector<render::Camera> cameras_;
  Eigen::Isometry3f shift_ = Eigen::Isometry3f::Identity();
  const Mesh* object_mesh_ = nullptr;
  std::unique_ptr<Sensor> sensor_;
  std::vector<Rng> rng_current_, rng_goal_;
  std::vector<Eigen::Quaterniond> goal_of_;  ///< the goal each env's cached cloud shows
  std::vector<std::int64_t> version_;
  std::vector<PointCloud> goal_cloud_;
  std::vector<Eigen::Vector3f> goal_centroid_;
  VisionTimers timers_;
};

}  // namespace reorient
