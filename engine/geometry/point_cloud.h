// Coloured point clouds and the operations the encoder pipeline applies to them.
//
// Layout: a PointCloud of N points is one contiguous float32 buffer of N * 6 values, row-major:
//   x y z r g b   x y z r g b   ...
// xyz in metres (or unit-sphere units after normalise), rgb in [0, 1]. This is exactly the
// (N, 6) tensor the encoder reads, so torch::from_blob(cloud.data(), {N, 6}) needs no copy.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/rng.h"
#include "engine/geometry/so3.h"

namespace reorient {

class PointCloud {
 public:
  static constexpr int kStride = 6;
  using Matrix = Eigen::Matrix<float, Eigen::Dynamic, kStride, Eigen::RowMajor>;

  PointCloud() = default;
  explicit PointCloud(std::size_t n) : data_(n * kStride, 0.f) {}

  std::size_t size() const { return data_.size() / kStride; }
  bool empty() const { return data_.empty(); }

  float* data() { return data_.data(); }
  const float* data() const { return data_.data(); }
  std::vector<float>& values() { return data_; }
  const std::vector<float>& values() const { return data_; }

  float* point(std::size_t i) { return data_.data() + i * kStride; }
  const float* point(std::size_t i) const { return data_.data() + i * kStride; }
  Eigen::Map<Eigen::Vector3f> xyz(std::size_t i) { return Eigen::Map<Eigen::Vector3f>(point(i)); }
  Eigen::Map<const Eigen::Vector3f> xyz(std::size_t i) const {
    return Eigen::Map<const Eigen::Vector3f>(point(i));
  }
  Eigen::Map<Eigen::Vector3f> rgb(std::size_t i) { return Eigen::Map<Eigen::Vector3f>(point(i) + 3); }
  Eigen::Map<const Eigen::Vector3f> rgb(std::size_t i) const {
    return Eigen::Map<const Eigen::Vector3f>(point(i) + 3);
  }

  void push_back(const Eigen::Vector3f& xyz, const Eigen::Vector3f& rgb);
  void reserve(std::size_t n) { data_.reserve(n * kStride); }

  /// (N, 6) view of the buffer.
  Eigen::Map<Matrix> matrix() { return {data_.data(), static_cast<Eigen::Index>(size()), kStride}; }
  Eigen::Map<const Matrix> matrix() const {
    return {data_.data(), static_cast<Eigen::Index>(size()), kStride};
  }

 private:
  std::vector<float> data_;
};

/// Mean of the xyz columns. Throws std::invalid_argument on an empty cloud.
Eigen::Vector3f centroid(const PointCloud& cloud);

struct Normalisation {
  Eigen::Vector3f centroid;  ///< pre-normalisation centroid (m)
  float scale;               ///< the factor xyz were multiplied by after centring
};
/// Centre at the centroid and scale so that the farthest point has norm 1 (a single point or
/// coincident points: scale 1). Returns what was done so it can be undone.
Normalisation normalise_unit_sphere(PointCloud* cloud);

/// Rotate xyz about the origin by q (active).
void rotate(PointCloud* cloud, const so3::Quat& q);
/// Translate xyz by t.
void translate(PointCloud* cloud, const Eigen::Vector3f& t);

/// Exactly n points: a random subset without replacement when the cloud has more, all points
/// plus random duplicates when it has fewer. Throws std::invalid_argument if the cloud is empty.
PointCloud resample(const PointCloud& cloud, std::size_t n, Rng& rng);

/// Add N(0, sigma^2) noise to xyz, each component clipped to [-clip, clip] (clip <= 0: no clip).
void jitter(PointCloud* cloud, float sigma, float clip, Rng& rng);

/// Random permutation of the points.
void shuffle(PointCloud* cloud, Rng& rng);

enum class OcclusionMode {
  kPlane,        ///< remove the points beyond a plane with a uniformly random normal
  kVisibleSide,  ///< keep what a camera in a random direction sees: drop the far side along it
};
REORIENT_ENUM_NAMES(OcclusionMode, {OcclusionMode::kPlane, "plane"},
                    {OcclusionMode::kVisibleSide, "visible_side"})
/// One-sided occlusion of the curriculum: remove `fraction` (in [0, 1)) of the points, those
/// farthest along a uniformly random direction (plane cut), or those on the side facing away
/// from a random viewpoint (visible-side cut). At least one point is kept.
///
/// Exactly k = min(round(fraction * N), N - 1) points are removed; the kept points keep their
/// order. Throws std::invalid_argument for an empty cloud or a fraction outside [0, 1).
///  * kPlane: a quantile cut -- the k points farthest along a uniformly random direction (the
///    far side of a plane with that normal).
///  * kVisibleSide: an approximation of camera self-occlusion. A camera sits far away in a
///    uniformly random direction d from the cloud; the points are projected onto the image plane orthogonal to d and
///    binned on a square grid whose cell is twice the spacing of the visible layer (derived from
///    the projected extent and N: ~N/2 points over it). In each cell the point nearest the
///    camera is visible and so is everything within a depth band behind it; points deeper than
///    the band are hidden. The band is chosen so that exactly k points are removed (the k
///    largest depths behind their cell's nearest point: the limit of bisecting the band). If
///    fewer than k points lie behind a nearer point even at a zero band, the remainder are the
///    farthest from the camera along d.
PointCloud occlude(const PointCloud& cloud, double fraction, OcclusionMode mode, Rng& rng);

/// The kVisibleSide cut for a given camera: `to_camera` (need not be unit; throws on zero) points
/// from the cloud towards a camera far away. occlude(kVisibleSide) calls this with a uniformly
/// random direction.
PointCloud occlude_visible_side(const PointCloud& cloud, double fraction,
                                const Eigen::Vector3d& to_camera);

}  // namespace reorient
