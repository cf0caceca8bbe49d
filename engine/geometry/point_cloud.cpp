#include "engine/geometry/point_cloud.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace reorient {

void PointCloud::push_back(const Eigen::Vector3f& xyz, const Eigen::Vector3f& rgb) {
  data_.insert(data_.end(), {xyz.x(), xyz.y(), xyz.z(), rgb.x(), rgb.y(), rgb.z()});
}

Eigen::Vector3f centroid(const PointCloud& cloud) {
  if (cloud.empty()) throw std::invalid_argument("centroid: the point cloud is empty");
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < cloud.size(); ++i) sum += cloud.xyz(i).cast<double>();
  return (sum / static_cast<double>(cloud.size())).cast<float>();
}

Normalisation normalise_unit_sphere(PointCloud* cloud) {
  const Eigen::Vector3f c = centroid(*cloud);
  double max_norm = 0.0;
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    cloud->xyz(i) -= c;
    max_norm = std::max(max_norm, static_cast<double>(cloud->xyz(i).norm()));
  }
  const float scale = max_norm > 0.0 ? static_cast<float>(1.0 / max_norm) : 1.f;
  for (std::size_t i = 0; i < cloud->size(); ++i) cloud->xyz(i) *= scale;
  return {c, scale};
}

void rotate(PointCloud* cloud, const so3::Quat& q) {
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    cloud->xyz(i) = (r * cloud->xyz(i).cast<double>()).cast<float>();
  }
}

void translate(PointCloud* cloud, const Eigen::Vector3f& t) {
  for (std::size_t i = 0; i < cloud->size(); ++i) cloud->xyz(i) += t;
}

namespace {

void copy_point(const PointCloud& from, std::size_t i, PointCloud* to, std::size_t j) {
  std::copy_n(from.point(i), PointCloud::kStride, to->point(j));
}

// The cloud restricted to the points whose flag is false, in their original order.
PointCloud without(const PointCloud& cloud, const std::vector<bool>& removed) {
  std::size_t kept = 0;
  for (bool r : removed) kept += r ? 0 : 1;
  PointCloud out(kept);
  std::size_t j = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!removed[i]) copy_point(cloud, i, &out, j++);
  }
  return out;
}

// An orthonormal pair spanning the plane orthogonal to the unit vector d.
void plane_basis(const Eigen::Vector3d& d, Eigen::Vector3d* e1, Eigen::Vector3d* e2) {
  const Eigen::Vector3d helper =
      std::abs(d.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  *e1 = d.cross(helper).normalized();
  *e2 = d.cross(*e1);
}

// Indices of the `k` points with the largest (tier, key) pairs, compared lexicographically.
std::vector<bool> remove_top(const std::vector<int>& tier, const std::vector<double>& key,
                             std::size_t k) {
  std::vector<std::size_t> order(key.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  auto greater = [&](std::size_t a, std::size_t b) {
    if (tier[a] != tier[b]) return tier[a] > tier[b];
    if (key[a] != key[b]) return key[a] > key[b];
    return a < b;  // a total order: the same input always removes the same points
  };
  std::vector<bool> removed(key.size(), false);
  if (k == 0) return removed;
  std::nth_element(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(k - 1),
                   order.end(), greater);
  for (std::size_t i = 0; i < k; ++i) removed[order[i]] = true;
  return removed;
}

}  // namespace

PointCloud resample(const PointCloud& cloud, std::size_t n, Rng& rng) {
  const std::size_t m = cloud.size();
  if (m == 0) throw std::invalid_argument("resample: cannot resample an empty point cloud");
  PointCloud out(n);
  if (n <= m) {
    // Partial Fisher-Yates: the first n entries of a random permutation.
    std::vector<std::size_t> idx(m);
    std::iota(idx.begin(), idx.end(), std::size_t{0});
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t j = i + static_cast<std::size_t>(rng.below(m - i));
      std::swap(idx[i], idx[j]);
      copy_point(cloud, idx[i], &out, i);
    }
  } else {
    for (std::size_t i = 0; i < m; ++i) copy_point(cloud, i, &out, i);
    for (std::size_t i = m; i < n; ++i) copy_point(cloud, rng.below(m), &out, i);
  }
  return out;
}

void jitter(PointCloud* cloud, float sigma, float clip, Rng& rng) {
  if (!(sigma >= 0.f) || !std::isfinite(sigma)) {
    throw std::invalid_argument("jitter: sigma must be finite and >= 0, got " +
                                std::to_string(sigma));
  }
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    float* p = cloud->point(i);
    for (int c = 0; c < 3; ++c) {
      float e = static_cast<float>(sigma * rng.normal());
      if (clip > 0.f) e = std::clamp(e, -clip, clip);
      p[c] += e;
    }
  }
}

void shuffle(PointCloud* cloud, Rng& rng) {
  const std::size_t m = cloud->size();
  for (std::size_t i = m; i > 1; --i) {
    const std::size_t j = static_cast<std::size_t>(rng.below(i));
    if (j != i - 1) std::swap_ranges(cloud->point(i - 1), cloud->point(i), cloud->point(j));
  }
}

namespace {

// The number of points to remove; validates the arguments.
std::size_t removal_count(const PointCloud& cloud, double fraction, const char* fn) {
  if (!(fraction >= 0.0 && fraction < 1.0)) {
    throw std::invalid_argument(std::string(fn) + ": fraction must be in [0, 1), got " +
                                std::to_string(fraction));
  }
  const std::size_t n = cloud.size();
  if (n == 0) throw std::invalid_argument(std::string(fn) + ": the point cloud is empty");
  return std::min(static_cast<std::size_t>(std::llround(fraction * static_cast<double>(n))),
                  n - 1);
}

// Distance of each point behind the camera-facing extreme along the unit vector d (>= 0).
std::vector<double> depths(const PointCloud& cloud, const Eigen::Vector3d& d) {
  std::vector<double> far(cloud.size());
  double front = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    far[i] = d.dot(cloud.xyz(i).cast<double>());
    front = std::max(front, far[i]);
  }
  for (double& f : far) f = front - f;
  return far;
}

}  // namespace

PointCloud occlude(const PointCloud& cloud, double fraction, OcclusionMode mode, Rng& rng) {
  const std::size_t k = removal_count(cloud, fraction, "occlude");
  const Eigen::Vector3d d = so3::random_axis(rng);
  if (mode == OcclusionMode::kVisibleSide) return occlude_visible_side(cloud, fraction, d);
  // The plane cut: with the camera far along d, remove the k points farthest from it.
  return without(cloud, remove_top(std::vector<int>(cloud.size(), 0), depths(cloud, d), k));
}

PointCloud occlude_visible_side(const PointCloud& cloud, double fraction,
                                const Eigen::Vector3d& to_camera) {
  const std::size_t k = removal_count(cloud, fraction, "occlude_visible_side");
  const double norm = to_camera.norm();
  if (!(norm > 0.0) || !std::isfinite(norm)) {
    throw std::invalid_argument("occlude_visible_side: the camera direction must be non-zero");
  }
  const Eigen::Vector3d d = to_camera / norm;
  const std::size_t n = cloud.size();
  const std::vector<double> far = depths(cloud, d);
  std::vector<int> tier(n, 0);
  if (k == 0) return cloud;

  // Bin the points on a grid in the image plane orthogonal to d.
  Eigen::Vector3d e1, e2;
  plane_basis(d, &e1, &e2);
  std::vector<Eigen::Vector2d> uv(n);
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = cloud.xyz(i).cast<double>();
    uv[i] = {e1.dot(p), e2.dot(p)};
    lo = lo.cwiseMin(uv[i]);
    hi = hi.cwiseMax(uv[i]);
  }
  // A surface seen from any side shows about two layers (front and back), so the front layer
  // holds ~n/2 points over the projected extent; cells are twice that layer's spacing. (The
  // second term keeps a cloud that projects onto a line from getting zero-size cells.)
  const Eigen::Vector2d extent = hi - lo;
  const double area = std::max(extent.x() * extent.y(),
                               std::pow(std::max(extent.x(), extent.y()), 2) / n);
  const double cell = area > 0.0 ? 2.0 * std::sqrt(area / (0.5 * n)) : 1.0;
  std::unordered_map<std::uint64_t, double> nearest;  // cell -> smallest depth in it
  std::vector<std::uint64_t> cell_of(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto cx = static_cast<std::uint64_t>((uv[i].x() - lo.x()) / cell);
    const auto cy = static_cast<std::uint64_t>((uv[i].y() - lo.y()) / cell);
    cell_of[i] = (cx << 32) ^ cy;
    auto [it, inserted] = nearest.emplace(cell_of[i], far[i]);
    if (!inserted) it->second = std::min(it->second, far[i]);
  }
  // Depth behind the nearest point of the same cell. The points removed are those beyond the
  // depth band; the band is the k-th largest excess (the exact result of bisecting the band),
  // and if fewer than k points lie behind a nearer one, the rest are the farthest along d.
  std::vector<double> key(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double excess = far[i] - nearest[cell_of[i]];
    tier[i] = excess > 0.0 ? 1 : 0;
    key[i] = excess > 0.0 ? excess : far[i];
  }
  return without(cloud, remove_top(tier, key, k));
}

}  // namespace reorient
