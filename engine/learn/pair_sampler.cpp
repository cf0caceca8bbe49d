#include "engine/learn/pair_sampler.h"

#include <ATen/Parallel.h>

#include <cmath>
#include <stdexcept>

#include "engine/core/numbers.h"
#include "engine/geometry/mesh.h"
#include "engine/geometry/point_cloud.h"
#include "engine/geometry/so3.h"

namespace reorient::learn {

PairSampler::PairSampler(std::vector<const ObjectModel*> objects, int num_points, int angle_bins,
                         OcclusionConfig occlusion, AugmentConfig augment)
    : objects_(std::move(objects)),
      num_points_(num_points),
      angle_bins_(angle_bins),
      occlusion_(std::move(occlusion)),
      augment_(augment) {
  if (objects_.empty()) throw std::invalid_argument("PairSampler: no objects");
  if (num_points_ < 1 || angle_bins_ < 1)
    throw std::invalid_argument("PairSampler: num_points and angle_bins must be >= 1");
}

std::vector<PairPlan> PairSampler::epoch_plan(int pairs_per_object, double occlusion_probability,
                                              Rng& rng) const {
  std::vector<PairPlan> plan;
  plan.reserve(objects_.size() * pairs_per_object);
  for (std::size_t o = 0; o < objects_.size(); ++o)
    for (int i = 0; i < pairs_per_object; ++i)
      plan.push_back({static_cast<int>(o), i % angle_bins_, false});
  for (auto& p : plan) p.occlude = rng.bernoulli(occlusion_probability);
  for (std::size_t i = plan.size(); i > 1; --i) std::swap(plan[i - 1], plan[rng.below(i)]);
  return plan;
}

namespace {

PointCloud make_cloud(const ObjectModel& obj, const so3::Quat& q, int n, bool occlude_it,
                      const OcclusionConfig& occ, const AugmentConfig& aug, Rng& rng) {
  PointCloud cloud;
  if (occlude_it) {
    const double f = rng.uniform(occ.min_fraction, occ.max_fraction);
    const auto dense = static_cast<std::size_t>(std::ceil(n / std::max(1e-3, 1.0 - f))) + 8;
    PointCloud full = sample_surface(obj.mesh, dense, rng);
    rotate(&full, q);
    cloud = resample(occlude(full, f, occ.mode, rng), n, rng);
  } else {
    cloud = sample_surface(obj.mesh, n, rng);
    rotate(&cloud, q);
  }
  if (aug.jitter_sigma > 0) jitter(&cloud, aug.jitter_sigma, aug.jitter_clip, rng);
  if (aug.shuffle) shuffle(&cloud, rng);
  return cloud;
}

}  // namespace

PairBatch PairSampler::make_batch(const std::vector<PairPlan>& plans, std::size_t begin,
                                  std::size_t end, const Rng& base) const {
  if (end > plans.size() || begin >= end) throw std::invalid_argument("make_batch: bad range");
  const auto b = static_cast<std::int64_t>(end - begin);
  const std::int64_t n = num_points_;
  PairBatch out;
  out.clouds1 = torch::empty({b, n, 6}, torch::kFloat32);
  out.clouds2 = torch::empty({b, n, 6}, torch::kFloat32);
  out.angle = torch::empty({b}, torch::kFloat32);
  out.q1 = torch::empty({b, 4}, torch::kFloat64);
  out.q2 = torch::empty({b, 4}, torch::kFloat64);
  out.object.resize(b);
  out.occluded.resize(b);
  float* c1 = out.clouds1.data_ptr<float>();
  float* c2 = out.clouds2.data_ptr<float>();
  float* ang = out.angle.data_ptr<float>();
  double* q1p = out.q1.data_ptr<double>();
  double* q2p = out.q2.data_ptr<double>();
  at::parallel_for(0, b, 1, [&](std::int64_t lo, std::int64_t hi) {
    for (std::int64_t k = lo; k < hi; ++k) {
      const std::size_t idx = begin + static_cast<std::size_t>(k);
      const PairPlan& p = plans[idx];
      Rng rng = base.split(idx);
      const double width = kPi / angle_bins_;
      const double theta = std::min(kPi, (p.bin + rng.uniform()) * width);
      const so3::Quat qa = so3::random_uniform(rng);
      const so3::Quat qb = (qa * so3::random_at_angle(theta, rng)).normalized();
      const int side = p.occlude ? 1 + static_cast<int>(rng.below(2)) : 0;
      const ObjectModel& obj = *objects_[p.object];
      const PointCloud a = make_cloud(obj, qa, n, side == 1, occlusion_, augment_, rng);
      const PointCloud bcl = make_cloud(obj, qb, n, side == 2, occlusion_, augment_, rng);
      std::copy(a.data(), a.data() + n * 6, c1 + k * n * 6);
      std::copy(bcl.data(), bcl.data() + n * 6, c2 + k * n * 6);
      ang[k] = static_cast<float>(so3::geodesic(qa, qb));
      const auto wa = so3::to_wxyz(qa), wb = so3::to_wxyz(qb);
      for (int j = 0; j < 4; ++j) q1p[k * 4 + j] = wa[j], q2p[k * 4 + j] = wb[j];
      out.object[k] = p.object;
      out.occluded[k] = side;
    }
  });
  return out;
}

}  // namespace reorient::learn
