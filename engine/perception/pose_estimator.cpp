#include "engine/perception/pose_estimator.h"

// The colour-augmented feature below is a point type of ours: PCL's templates are instantiated
// from their implementation headers in this file instead of its precompiled set.
#define PCL_NO_PRECOMPILE
#include <pcl/features/fpfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_representation.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <pcl/registration/transformation_estimation_point_to_plane_lls.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <mutex>
#include <stdexcept>

#include "engine/core/numbers.h"
#include "engine/core/rng.h"

/// FPFH's 33 bins and the point's colour (rgb x the feature colour weight): the features that
/// the global search's correspondences are drawn from. Geometry alone cannot match a point of a
/// sphere-like peach, or one cube face, to the right place on the model.
struct ColourFpfh {
  float histogram[36];
  static constexpr int descriptorSize() { return 36; }
};
POINT_CLOUD_REGISTER_POINT_STRUCT(ColourFpfh, (float[36], histogram, histogram))
namespace pcl {
template <>
class DefaultPointRepresentation<ColourFpfh> : public DefaultFeatureRepresentation<ColourFpfh> {};
}  // namespace pcl

namespace reorient::perception {
namespace {

using P = pcl::PointXYZRGBNormal;
using Cloud = pcl::PointCloud<P>;
using Features = pcl::PointCloud<ColourFpfh>;

double now_s() {
  using clock = std::chrono::steady_clock;
  return std::chrono::duration<double>(clock::now().time_since_epoch()).count();
}

/// The matching metric: xyz in metres and rgb (in [0, 1]) times the colour weight.
class ColourRepresentation : public pcl::PointRepresentation<P> {
 public:
  explicit ColourRepresentation(float weight) : weight_(weight) {
    nr_dimensions_ = 6;
    trivial_ = false;
  }
  void copyToFloatArray(const P& p, float* out) const override {
    out[0] = p.x, out[1] = p.y, out[2] = p.z;
    out[3] = weight_ * p.r / 255.f, out[4] = weight_ * p.g / 255.f, out[5] = weight_ * p.b / 255.f;
  }

 private:
  float weight_;
};

std::uint8_t to_byte(float v) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.f, 1.f) * 255.f));
}

/// xyz - `shift`, rgb as bytes.
Cloud::Ptr to_pcl(const PointCloud& in, const Eigen::Vector3f& shift) {
  Cloud::Ptr out(new Cloud);
  out->resize(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    P& p = (*out)[i];
    const Eigen::Vector3f x = in.xyz(i) - shift;
    p.x = x.x(), p.y = x.y(), p.z = x.z();
    p.r = to_byte(in.rgb(i).x()), p.g = to_byte(in.rgb(i).y()), p.b = to_byte(in.rgb(i).z());
  }
  return out;
}

/// Voxel grid (averages xyz and colour), then normals over `radius`, each turned away from the
/// cloud's centroid (the benchmark objects are convex enough for that to mean outward).
/// Without `normals` (tracking: point-to-plane reads the model's normals only) the voxel grid
/// alone.
Cloud::Ptr prepare(const Cloud::Ptr& raw, double voxel, double normal_radius, bool normals = true) {
  Cloud::Ptr down(new Cloud);
  pcl::VoxelGrid<P> grid;
  grid.setInputCloud(raw);
  grid.setLeafSize(float(voxel), float(voxel), float(voxel));
  grid.setDownsampleAllData(true);
  grid.filter(*down);
  if (down->size() < 3 || !normals) return down;
  pcl::NormalEstimation<P, P> ne;
  ne.setInputCloud(down);
  ne.setSearchMethod(pcl::search::KdTree<P>::Ptr(new pcl::search::KdTree<P>));
  ne.setRadiusSearch(normal_radius);
  ne.compute(*down);  // writes normal_x/y/z and curvature only
  Eigen::Vector3f c = Eigen::Vector3f::Zero();
  for (const P& p : *down) c += p.getVector3fMap();
  c /= float(down->size());
  Cloud::Ptr kept(new Cloud);
  kept->reserve(down->size());
  for (P p : *down) {
    if (!std::isfinite(p.normal_x)) continue;  // too few neighbours
    if (p.getNormalVector3fMap().dot(p.getVector3fMap() - c) < 0) {
      p.normal_x = -p.normal_x, p.normal_y = -p.normal_y, p.normal_z = -p.normal_z;
    }
    kept->push_back(p);
  }
  return kept;
}

Features::Ptr features_of(const Cloud::Ptr& cloud, double radius, double colour_weight) {
  pcl::PointCloud<pcl::FPFHSignature33> fpfh;
  pcl::FPFHEstimation<P, P, pcl::FPFHSignature33> est;
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  est.setSearchMethod(pcl::search::KdTree<P>::Ptr(new pcl::search::KdTree<P>));
  est.setRadiusSearch(radius);
  est.compute(fpfh);
  Features::Ptr out(new Features);
  out->resize(fpfh.size());
  const float w = float(colour_weight) / 255.f;
  for (std::size_t i = 0; i < fpfh.size(); ++i) {
    std::copy(fpfh[i].histogram, fpfh[i].histogram + 33, (*out)[i].histogram);
    const P& p = (*cloud)[i];
    (*out)[i].histogram[33] = w * p.r, (*out)[i].histogram[34] = w * p.g;
    (*out)[i].histogram[35] = w * p.b;
  }
  return out;
}

Eigen::Isometry3d isometry(const Eigen::Matrix4f& m) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d r = m.topLeftCorner<3, 3>().cast<double>();
  // Re-orthonormalise (float products drift).
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0) r = -r;
  t.linear() = r;
  t.translation() = m.topRightCorner<3, 1>().cast<double>();
  return t;
}

}  // namespace

struct PoseEstimator::Impl {
  Cloud::Ptr model;  ///< object frame, downsampled, with normals
  Features::Ptr model_features;
  std::shared_ptr<ColourRepresentation> rep;
  std::uint64_t seed = 1;

  struct Observed {
    Cloud::Ptr cloud;       ///< centred at `centre`
    Eigen::Vector3f centre;
  };
  Observed observe(const PointCloud& in, const PoseEstimatorConfig& c, bool normals) const {
    Observed o;
    o.centre = in.empty() ? Eigen::Vector3f::Zero() : centroid(in);
    o.cloud = prepare(to_pcl(in, o.centre), c.voxel_m, c.normal_radius_m, normals);
    return o;
  }

  /// Fitness and inlier rmse of `t` (centred observed -> object).
  void score(const Cloud& obs, const Eigen::Matrix4f& t, double threshold, PoseEstimate* e) const {
    Cloud moved;
    pcl::transformPointCloud(obs, moved, t);
    std::vector<int> idx;
    std::vector<float> d2;
    nearest(moved, &idx, &d2);
    long inliers = 0;
    double sq = 0;
    for (std::size_t i = 0; i < moved.size(); ++i) {
      if (d2[i] > threshold * threshold) continue;
      ++inliers;
      sq += ((*model)[std::size_t(idx[i])].getVector3fMap() - moved[i].getVector3fMap())
                .squaredNorm();
    }
    e->fitness = moved.empty() ? 0.0 : double(inliers) / double(moved.size());
    e->rmse = inliers > 0 ? std::sqrt(sq / double(inliers)) : 0.0;
  }

  /// The nearest model point of every point of `cloud` in the colour metric, as one FLANN
  /// query batch. (PCL's per-point searches enter an OpenMP region per query, whose start and
  /// end were half of a tracking step's time on this VM.)
  void nearest(const Cloud& cloud, std::vector<int>* idx, std::vector<float>* d2) const {
    const std::size_t n = cloud.size();
    std::vector<float> q(n * std::size_t(dims));
    for (std::size_t i = 0; i < n; ++i) rep->copyToFloatArray(cloud[i], q.data() + i * dims);
    idx->assign(n, -1);
    d2->assign(n, std::numeric_limits<float>::infinity());
    if (n == 0) return;
    std::vector<std::size_t> found(n);
    flann::Matrix<float> queries(q.data(), n, std::size_t(dims));
    flann::Matrix<std::size_t> indices(found.data(), n, 1);
    flann::Matrix<float> dists(d2->data(), n, 1);
    flann::SearchParams params(-1, 0.f);  // exact search
    index->knnSearch(queries, indices, dists, 1, params);
    for (std::size_t i = 0; i < n; ++i) (*idx)[i] = static_cast<int>(found[i]);
  }

  /// The refinement from `guess` (centred observed -> object); false when it diverged.
  bool refine(const Cloud::Ptr& obs, const PoseEstimatorConfig& c, double max_distance,
              const Eigen::Matrix4f& guess, Eigen::Matrix4f* out) const {
    if (c.refinement == Refinement::kGicp) {
      Cloud aligned;
      pcl::GeneralizedIterativeClosestPoint<P, P> gicp;
      gicp.setInputSource(obs);
      gicp.setInputTarget(model);
      gicp.setMaxCorrespondenceDistance(max_distance);
      gicp.setMaximumIterations(c.icp_iterations);
      gicp.setTransformationEpsilon(1e-8);
      gicp.setEuclideanFitnessEpsilon(1e-10);
      gicp.align(aligned, guess);
      if (!gicp.hasConverged()) return false;
      *out = gicp.getFinalTransformation();
      return true;
    }
    // Point-to-plane ICP: correspondences in the colour metric within max_distance, each step
    // solved by PCL's linearised point-to-plane estimator on the model's normals. Converged when
    // a step moves less than 0.1 mm and 1 mrad.
    pcl::registration::TransformationEstimationPointToPlaneLLS<P, P> solve;
    Eigen::Matrix4f t = guess;
    Cloud moved;
    std::vector<int> idx;
    std::vector<float> d2;
    pcl::Correspondences corr;
    const float max_d2 = float(max_distance * max_distance);
    for (int it = 0; it < c.icp_iterations; ++it) {
      pcl::transformPointCloud(*obs, moved, t);
      nearest(moved, &idx, &d2);
      corr.clear();
      for (std::size_t i = 0; i < moved.size(); ++i)
        if (d2[i] <= max_d2) corr.emplace_back(int(i), idx[i], d2[i]);
      if (corr.size() < 6) return false;
      Eigen::Matrix4f step;
      solve.estimateRigidTransformation(moved, *model, corr, step);
      if (!step.allFinite()) return false;
      t = step * t;
      const double angle = Eigen::AngleAxisd(step.topLeftCorner<3, 3>().cast<double>()).angle();
      if (angle < 1e-3 && step.topRightCorner<3, 1>().norm() < 1e-4) break;
    }
    *out = t;
    return true;
  }

  static constexpr int dims = 6;
  std::vector<float> index_data;  ///< the model in the colour metric, row-major (n, 6)
  std::unique_ptr<flann::Index<flann::L2_Simple<float>>> index;
};

PoseEstimator::PoseEstimator(const Mesh& mesh, const PoseEstimatorConfig& config,
                             std::uint64_t seed)
    : config_(config), impl_(std::make_unique<Impl>()) {
  if (mesh.faces.empty()) throw std::invalid_argument("PoseEstimator: the mesh has no faces");
  Rng rng(seed);
  const PointCloud samples = sample_surface(mesh, std::size_t(config.model_points), rng);
  impl_->seed = seed;
  impl_->model = prepare(to_pcl(samples, Eigen::Vector3f::Zero()), config.voxel_m,
                         config.normal_radius_m);
  impl_->model_features =
      features_of(impl_->model, config.feature_radius_m, config.feature_colour_weight);
  impl_->rep = std::make_shared<ColourRepresentation>(float(config.colour_weight));
  const std::size_t m = impl_->model->size();
  impl_->index_data.resize(m * Impl::dims);
  for (std::size_t i = 0; i < m; ++i)
    impl_->rep->copyToFloatArray((*impl_->model)[i], impl_->index_data.data() + i * Impl::dims);
  impl_->index = std::make_unique<flann::Index<flann::L2_Simple<float>>>(
      flann::Matrix<float>(impl_->index_data.data(), m, Impl::dims),
      flann::KDTreeSingleIndexParams(15));
  impl_->index->buildIndex();
}

PoseEstimator::~PoseEstimator() = default;
PoseEstimator::PoseEstimator(PoseEstimator&&) noexcept = default;
PoseEstimator& PoseEstimator::operator=(PoseEstimator&&) noexcept = default;

PointCloud PoseEstimator::model_cloud() const {
  PointCloud out;
  out.reserve(impl_->model->size());
  for (const P& p : *impl_->model)
    out.push_back(p.getVector3fMap(), Eigen::Vector3f(p.r, p.g, p.b) / 255.f);
  return out;
}

namespace {
// PCL's prerejective draws its samples from std::rand: one global stream. Global searches are
// serialised and reseeded per call, so an estimate is a function of its inputs and seed.
std::mutex rand_mutex;

/// centred-observed -> object transform `t` as the object -> world pose.
Eigen::Isometry3d pose_of(const Eigen::Matrix4f& t, const Eigen::Vector3f& centre) {
  const Eigen::Isometry3d world_to_object =
      isometry(t) * Eigen::Translation3d(-centre.cast<double>());
  return world_to_object.inverse();
}
}  // namespace

PoseEstimate PoseEstimator::global(const PointCloud& observed, std::uint64_t seed) const {
  const double t0 = now_s();
  PoseEstimate e;
  const PoseEstimatorConfig& c = config_;
  const Impl::Observed o = impl_->observe(observed, c, /*normals=*/true);
  e.points = int(o.cloud->size());
  auto fail = [&](std::string why) {
    e.ok = false;
    e.stage = EstimateStage::kFailed;
    e.failure = std::move(why);
    e.seconds = now_s() - t0;
    return e;
  };
  if (e.points < c.min_points)
    return fail(std::to_string(e.points) + " observed points after the voxel grid (fewer than " +
                std::to_string(c.min_points) + ")");
  const Features::Ptr features = features_of(o.cloud, c.feature_radius_m, c.feature_colour_weight);
  Eigen::Matrix4f t;
  {
    pcl::SampleConsensusPrerejective<P, P, ColourFpfh> sac;
    sac.setInputSource(o.cloud);
    sac.setSourceFeatures(features);
    sac.setInputTarget(impl_->model);
    sac.setTargetFeatures(impl_->model_features);
    sac.setPointRepresentation(impl_->rep);
    sac.setMaximumIterations(c.ransac_iterations);
    sac.setNumberOfSamples(3);
    sac.setCorrespondenceRandomness(c.correspondence_randomness);
    sac.setSimilarityThreshold(float(c.similarity_threshold));
    sac.setMaxCorrespondenceDistance(c.inlier_distance_m);
    sac.setInlierFraction(float(c.min_inlier_fraction));
    Cloud aligned;
    std::lock_guard<std::mutex> lock(rand_mutex);
    std::srand(static_cast<unsigned>((impl_->seed * 0x9E3779B97F4A7C15ull) ^ seed));
    sac.align(aligned);
    if (!sac.hasConverged())
      return fail("global registration found no hypothesis with " +
                  std::to_string(c.min_inlier_fraction) + " of the points as inliers");
    t = sac.getFinalTransformation();
  }
  e.stage = EstimateStage::kGlobal;
  if (c.refinement != Refinement::kNone) {
    Eigen::Matrix4f r;
    if (impl_->refine(o.cloud, c, c.icp_max_distance_m, t, &r)) {
      t = r;
      e.stage = EstimateStage::kRefined;
    }
  }
  impl_->score(*o.cloud, t, c.inlier_distance_m, &e);
  e.ok = true;
  e.pose = pose_of(t, o.centre);
  e.seconds = now_s() - t0;
  return e;
}

PoseEstimate PoseEstimator::refine(const PointCloud& observed, const Eigen::Isometry3d& start,
                                   double max_distance_m) const {
  const double t0 = now_s();
  PoseEstimate e;
  const PoseEstimatorConfig& c = config_;
  const Impl::Observed o =
      impl_->observe(observed, c, /*normals=*/false);
  e.points = int(o.cloud->size());
  if (e.points < c.min_points) {
    e.failure = std::to_string(e.points) + " observed points after the voxel grid (fewer than " +
                std::to_string(c.min_points) + ")";
    e.seconds = now_s() - t0;
    return e;
  }
  const Eigen::Isometry3d guess_d = start.inverse() * Eigen::Translation3d(o.centre.cast<double>());
  const Eigen::Matrix4f guess = guess_d.matrix().cast<float>();
  Eigen::Matrix4f t = guess;
  if (c.refinement != Refinement::kNone &&
      !impl_->refine(o.cloud, c, max_distance_m > 0 ? max_distance_m : c.icp_max_distance_m,
                     guess, &t)) {
    e.failure = "the refinement did not converge";
    e.seconds = now_s() - t0;
    return e;
  }
  impl_->score(*o.cloud, t, c.inlier_distance_m, &e);
  e.ok = true;
  e.stage = EstimateStage::kTracked;
  e.pose = pose_of(t, o.centre);
  e.seconds = now_s() - t0;
  return e;
}

PoseEstimate PoseTracker::update(const PointCloud& observed) {
  const PoseEstimatorConfig& c = estimator_->config();
  const double t0 = now_s();
  ++calls_;
  ++since_global_;
  PoseEstimate e;
  if (has_last_) {
    e = estimator_->refine(observed, last_.pose, c.track_max_distance_m);
    if (e.points < c.min_points) return e;  // nothing to register: keep the last estimate
    const bool plausible =
        e.ok &&
        Eigen::AngleAxisd(last_.pose.linear().transpose() * e.pose.linear()).angle() <=
            c.reinit_jump_rad;
    if (plausible && e.fitness >= c.reinit_fitness) {
      last_ = e;
      return e;
    }
    // Below the bar: search globally again, at most every reinit_interval updates (a search
    // costs a hundred tracking steps); in between keep following.
    if (since_global_ < c.reinit_interval) {
      if (plausible) {
        last_ = e;
      } else if (e.ok) {
        e.ok = false;
        e.stage = EstimateStage::kFailed;
        e.failure = "the tracked pose jumped more than reinit_jump_rad";
      }
      return e;
    }
    if (!plausible) e.ok = false;
  }
  since_global_ = 0;
  PoseEstimate g = estimator_->global(observed, std::uint64_t(calls_));
  ++globals_;
  g.seconds = now_s() - t0;
  // A plausible tracked estimate that was merely below the fitness bar may beat the new search.
  if (e.ok && (!g.ok || e.fitness >= g.fitness)) {
    e.seconds = g.seconds;
    last_ = e;
    return e;
  }
  if (g.ok) {
    last_ = g;
    has_last_ = true;
  }
  return g;
}

Symmetry symmetry_of(const std::string& object) {
  if (object == "rubiks_cube") return Symmetry::kCube;
  if (object == "tuna_can") return Symmetry::kAxialZ;
  return Symmetry::kNone;
}

double rotation_error(const Eigen::Matrix3d& estimate, const Eigen::Matrix3d& truth,
                      Symmetry symmetry) {
  const Eigen::Matrix3d d = truth.transpose() * estimate;  // object-frame error
  auto angle = [](const Eigen::Matrix3d& r) {
    return std::acos(std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0));
  };
  switch (symmetry) {
    case Symmetry::kNone:
      return angle(d);
    case Symmetry::kAxialZ: {
      // Rotations about z and the flip of z: the angle between the axes, up to sign.
      const Eigen::Vector3d a = estimate.col(2), b = truth.col(2);
      return std::acos(std::clamp(std::abs(a.dot(b)), 0.0, 1.0));
    }
    case Symmetry::kCube: {
      // The 24 rotations of the cube: signed permutation matrices with determinant +1.
      double best = kPi;
      const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
      for (const auto& p : perms)
        for (int s = 0; s < 8; ++s) {
          Eigen::Matrix3d g = Eigen::Matrix3d::Zero();
          for (int i = 0; i < 3; ++i) g(i, p[i]) = (s >> i & 1) ? -1.0 : 1.0;
          if (g.determinant() < 0) continue;
          best = std::min(best, angle(d * g));
        }
      return best;
    }
  }
  return angle(d);
}

}  // namespace reorient::perception
