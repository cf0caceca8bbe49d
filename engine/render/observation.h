// From rendered RGB-D + segmentation to what the paper's policy sees: object pixels of every
// camera back-projected to world points (pinhole model), fused, resampled to a fixed size with a
// validity mask, jittered and shuffled; the goal cloud sampled from the canonical mesh at the
// goal orientation; and both clouds' centroids before normalisation.
//
// Current-cloud layout (N = num_points rows of x y z r g b, world frame, metres):
//  * M visible points, M >= N: a random subset of N without replacement; mask all 1.
//  * 0 < M < N: the M points (shuffled) in rows [0, M), mask 1; rows [M, N) repeat visible
//    points (so a consumer that ignores the mask sees no spurious geometry) with mask 0.
//  * M = 0: all rows zero, mask all 0, centroid (0, 0, 0).
// Jitter (N(0, sigma^2) per coordinate, clipped) is applied to the valid rows; shuffling permutes
// the valid rows. The centroid is that of the valid rows after jitter.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/core/rng.h"
#include "engine/geometry/mesh.h"
#include "engine/geometry/point_cloud.h"
#include "engine/render/renderer.h"

namespace reorient::render {

struct ObservationConfig {
  int num_points = 1024;        ///< rows of the current cloud
  int goal_points = 1024;       ///< points of the goal cloud
  double jitter_sigma = 0.002;  ///< m; 0 = no jitter
  double jitter_clip = 0.005;   ///< m; <= 0: no clip
  bool shuffle = true;

  template <class V>
  void visit(V& v) {
    v("num_points", num_points, "rows of the fused current cloud", Rule().ge(1));
    v("goal_points", goal_points, "points of the goal cloud", Rule().ge(1));
    v("jitter_sigma", jitter_sigma, "std of the point jitter (m), 0 = none", Rule().ge(0));
    v("jitter_clip", jitter_clip, "clip of each jitter component (m), <= 0 = none");
    v("shuffle", shuffle, "shuffle the visible points");
  }
};

/// Appends the world points of every pixel of env `env` whose segment is `segment` (and depth
/// > 0), seen by camera `cam` (cameras[cam] must be the camera the batch was rendered with).
void back_project(const RgbdBatch& batch, int env, int cam, const Camera& camera,
                  std::uint8_t segment, PointCloud* out);

/// The fused object points of one environment over every camera of the batch.
PointCloud fuse_views(const RgbdBatch& batch, int env, const std::vector<Camera>& cameras,
                      std::uint8_t segment = kObject);

struct MaskedCloud {
  PointCloud cloud;                ///< exactly n rows
  std::vector<std::uint8_t> mask;  ///< n entries, 1 = a rendered point, 0 = padding
  std::size_t visible = 0;         ///< rows with mask 1 (min(M, n))
};
/// Resampling, jitter and shuffling as documented at the top of this file.
MaskedCloud resample_with_mask(const PointCloud& points, std::size_t n, double jitter_sigma,
                               double jitter_clip, bool shuffle, Rng& rng);

/// `points` points sampled from the mesh surface in its canonical frame, rotated by `goal` and
/// translated to `position` (world).
PointCloud goal_cloud(const Mesh& mesh, const so3::Quat& goal, const Eigen::Vector3f& position,
                      std::size_t points, Rng& rng, float scale = 1.f);

/// What the policy sees of one environment.
struct PolicyObservation {
  MaskedCloud current;
  PointCloud goal;
  Eigen::Vector3f current_centroid = Eigen::Vector3f::Zero();  ///< of the valid rows
  Eigen::Vector3f goal_centroid = Eigen::Vector3f::Zero();
};

/// The goal of one environment.
struct GoalSpec {
  const Mesh* mesh = nullptr;  ///< the object's canonical mesh
  so3::Quat orientation = so3::Quat::Identity();
  Eigen::Vector3f position = Eigen::Vector3f::Zero();  ///< where the goal cloud is placed
  float scale = 1.f;
};

/// Seconds spent per stage of the last observe() call (render timings from the renderer).
struct ObserveTimings {
  double draw_s = 0, readback_s = 0, back_projection_s = 0, resampling_s = 0;
  double goal_s = 0;  ///< sampling the goal clouds (callers may cache them instead)
};

/// Renders every environment through the rig and returns, per environment, exactly the
/// observation of the paper's point-cloud policies. `goals` has one entry per environment.
/// `rng` drives resampling, jitter, shuffling and goal sampling.
std::vector<PolicyObservation> observe(Renderer* renderer, const std::vector<Camera>& rig,
                                       const std::vector<SceneInstances>& envs,
                                       const std::vector<GoalSpec>& goals,
                                       const ObservationConfig& config, Rng& rng,
                                       ObserveTimings* timings = nullptr);

}  // namespace reorient::render
