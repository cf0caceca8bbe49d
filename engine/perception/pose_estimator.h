// The classical pose estimator of the registration baselines (the paper's "teacher (estimator)"
// and "flow (registration)" rows; it used FoundationPose and Open3D's coloured ICP, we use PCL):
// the pose of a known object from the fused partial cloud the cameras give of it.
//
// Registration runs from the observed cloud (source, world frame) to points sampled once from
// the object's canonical textured mesh (target, object frame), both voxel-downsampled, with
// normals. The result T maps world to object points; the pose is T^-1 (object -> world).
//  * global: FPFH features + SampleConsensusPrerejective, after moving the observed centroid onto
//    the model's (the transform is composed back). Hypotheses are scored on xyz *and* colour (a
//    6-d nearest-neighbour metric, rgb x colour_weight): the cube and the can are geometrically
//    symmetric, and only their colour patterns tell the 24 (cube) or infinitely many (can)
//    geometric fits apart; a geometric score picks one of them at random.
//  * refine: point-to-plane ICP from the global result or from a given start: correspondences
//    in the same colour-aware metric (one batched FLANN query per iteration), each step solved by
//    PCL's linearised point-to-plane estimator on the model's normals; or PCL's GICP (geometric
//    correspondences; measured worse and slower on the cube, `reorient bench estimator`). PCL's
//    ICP defaults (10 iterations, an unbounded correspondence distance) are not used.
//  * track (PoseTracker): refine from the previous step's estimate; global again when the
//    fitness falls below reinit_fitness or the rotation jumps implausibly (at most every
//    reinit_interval updates, keeping the better of the two), or there is none yet.
// Fitness is the fraction of the (downsampled) observed points within inlier_distance_m of a
// model point in the 6-d metric; rmse the xyz distance of those inliers.
//
// Failure is an answer, not an exception: a cloud with fewer than min_points points after
// downsampling (a fully occluded object), or a registration that does not converge, returns
// ok = false with the reason, and a tracker keeps its last estimate.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>

#include "engine/core/config.h"
#include "engine/geometry/mesh.h"
#include "engine/geometry/point_cloud.h"

namespace reorient::perception {

enum class Refinement { kNone, kPointToPlane, kGicp };
REORIENT_ENUM_NAMES(Refinement, {Refinement::kNone, "none"},
                    {Refinement::kPointToPlane, "point_to_plane"}, {Refinement::kGicp, "gicp"})

struct PoseEstimatorConfig {
  int model_points = 4000;          ///< samples of the canonical mesh (before the voxel grid)
  double voxel_m = 0.004;           ///< voxel grid leaf of both clouds
  double normal_radius_m = 0.01;    ///< normals (both clouds)
  double feature_radius_m = 0.02;   ///< FPFH support
  double colour_weight = 0.05;      ///< m per unit of rgb in the 6-d metric (0 = geometry only)
  double feature_colour_weight = 400; ///< FPFH units (each of its 3 histograms sums to 100) per unit of rgb
  int ransac_iterations = 4000;     ///< prerejective hypotheses (it has no early exit)
  int correspondence_randomness = 3;
  double similarity_threshold = 0.85;  ///< polygonal edge-length prerejection
  double inlier_distance_m = 0.006;    ///< inlier threshold (6-d metric)
  double min_inlier_fraction = 0.5;    ///< a global result below this is a failure
  Refinement refinement = Refinement::kPointToPlane;
  double icp_max_distance_m = 0.01;  ///< correspondence distance of the refinement
  int icp_iterations = 30;
  double track_max_distance_m = 0.008;  ///< tracking: correspondence distance
  double reinit_fitness = 0.6;          ///< tracking: global again below this fitness
  double reinit_jump_rad = 0.6;         ///< tracking: global again when a step rotates more
  int reinit_interval = 10;             ///< tracking: updates between global searches at most
  int min_points = 20;                  ///< fewer observed points (downsampled): failure

  template <class V>
  void visit(V& v) {
    v("model_points", model_points, "points sampled from the canonical mesh", Rule().ge(100).le(200000));
    v("voxel_m", voxel_m, "voxel grid leaf of both clouds (m)", Rule().gt(0.0005).le(0.05));
    v("normal_radius_m", normal_radius_m, "radius of the normal estimation (m)", Rule().gt(0).le(0.1));
    v("feature_radius_m", feature_radius_m, "radius of the FPFH features (m)", Rule().gt(0).le(0.2));
    v("colour_weight", colour_weight, "metres per unit of rgb in the matching metric (0 = xyz only)",
      Rule().ge(0).le(1));
    v("feature_colour_weight", feature_colour_weight,
      "weight of the point's rgb beside FPFH's bins in the global search's features (0 = FPFH only)",
      Rule().ge(0).le(1000));
    v("ransac_iterations", ransac_iterations, "global registration hypotheses", Rule().ge(10).le(1000000));
    v("correspondence_randomness", correspondence_randomness,
      "nearest features each sample draws from", Rule().ge(1).le(50));
    v("similarity_threshold", similarity_threshold, "edge-length similarity of the prerejection",
      Rule().ge(0).lt(1));
    v("inlier_distance_m", inlier_distance_m, "inlier threshold of the fitness (m)", Rule().gt(0).le(0.1));
    v("min_inlier_fraction", min_inlier_fraction, "global results with less fitness fail",
      Rule().ge(0).le(1));
    v("refinement", refinement, "\"point_to_plane\", \"gicp\" or \"none\"");
    v("icp_max_distance_m", icp_max_distance_m, "correspondence distance of the refinement (m)",
      Rule().gt(0).le(0.1));
    v("icp_iterations", icp_iterations, "iterations of the refinement", Rule().ge(1).le(1000));
    v("track_max_distance_m", track_max_distance_m, "tracking: correspondence distance (m)",
      Rule().gt(0).le(0.1));
    v("reinit_fitness", reinit_fitness, "tracking: global registration again below this fitness",
      Rule().ge(0).le(1));
    v("reinit_jump_rad", reinit_jump_rad, "tracking: global again when one step rotates more (rad)",
      Rule().gt(0));
    v("reinit_interval", reinit_interval,
      "tracking: a global search again at most every this many updates (1 = whenever needed)",
      Rule().ge(1).le(100000));
    v("min_points", min_points, "observed points (after the voxel grid) below which it fails",
      Rule().ge(3));
  }
};

/// Which path produced an estimate.
enum class EstimateStage { kFailed, kGlobal, kRefined, kTracked };
REORIENT_ENUM_NAMES(EstimateStage, {EstimateStage::kFailed, "failed"},
                    {EstimateStage::kGlobal, "global"}, {EstimateStage::kRefined, "refined"},
                    {EstimateStage::kTracked, "tracked"})

struct PoseEstimate {
  bool ok = false;
  EstimateStage stage = EstimateStage::kFailed;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< object -> world
  double fitness = 0;   ///< fraction of observed points with a model point within the threshold
  double rmse = 0;      ///< m, of those inliers
  double seconds = 0;   ///< wall time of this estimate
  int points = 0;       ///< observed points after the voxel grid
  std::string failure;  ///< why, when !ok
};

/// One object's estimator (immutable after construction: estimate from several threads with
/// one instance; the global search draws from its own seed per call).
class PoseEstimator {
 public:
  /// Throws std::invalid_argument for an empty mesh.
  PoseEstimator(const Mesh& mesh, const PoseEstimatorConfig& config, std::uint64_t seed = 1);
  ~PoseEstimator();
  PoseEstimator(PoseEstimator&&) noexcept;
  PoseEstimator& operator=(PoseEstimator&&) noexcept;

  /// Global registration, then the configured refinement (stage kRefined; kGlobal with
  /// refinement "none"). `observed`: world-frame xyz rgb.
  PoseEstimate global(const PointCloud& observed, std::uint64_t seed = 0) const;
  /// The refinement alone from `start` (object -> world), with `max_distance_m` (<= 0: the
  /// config's icp_max_distance_m).
  PoseEstimate refine(const PointCloud& observed, const Eigen::Isometry3d& start,
                      double max_distance_m = 0) const;

  const PoseEstimatorConfig& config() const { return config_; }
  /// The model cloud after the voxel grid (object frame), for reports.
  PointCloud model_cloud() const;

 private:
  struct Impl;
  PoseEstimatorConfig config_;
  std::unique_ptr<Impl> impl_;
};

/// Tracking from the previous estimate (file comment).
class PoseTracker {
 public:
  explicit PoseTracker(const PoseEstimator& estimator) : estimator_(&estimator) {}
  /// The estimate of this step. A failure keeps the last good pose in last().
  PoseEstimate update(const PointCloud& observed);
  /// Forget the last estimate (a new episode): the next update is global.
  void reset() { has_last_ = false; calls_ = 0; since_global_ = 1 << 30; }
  bool has_last() const { return has_last_; }
  /// The last good estimate (meaningful when has_last()).
  const PoseEstimate& last() const { return last_; }
  int global_calls() const { return globals_; }

 private:
  const PoseEstimator* estimator_;
  PoseEstimate last_;
  bool has_last_ = false;
  long calls_ = 0;
  long since_global_ = 1 << 30;  ///< updates since the last global search
  int globals_ = 0;
};

/// Rotation error (rad) of an estimate against the truth; with a symmetry, the smallest over the
/// object's geometric symmetries (see symmetry_of).
enum class Symmetry { kNone, kCube, kAxialZ };
REORIENT_ENUM_NAMES(Symmetry, {Symmetry::kNone, "none"}, {Symmetry::kCube, "cube"},
                    {Symmetry::kAxialZ, "axial_z"})
/// The geometric symmetry of a library object: rubiks_cube the cube's 24 rotations, tuna_can
/// any rotation about its axis (object z; the lids differ, so no flip); others none.
Symmetry symmetry_of(const std::string& object);
double rotation_error(const Eigen::Matrix3d& estimate, const Eigen::Matrix3d& truth,
                      Symmetry symmetry = Symmetry::kNone);

}  // namespace reorient::perception
