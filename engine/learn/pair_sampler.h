// Training pairs for the metric encoder: two clouds of the same object at orientations q1, q2
// with a controlled relative angle, each resampled independently from the mesh (the paper
// stresses independent sampling: the encoder must not match points, only orientations).
//
// One pair: a relative-angle bin b of `angle_bins` equal bins over [0, pi], theta ~ U(bin b),
// q1 ~ uniform SO(3), q2 = q1 * (rotation of exactly theta about a random axis), so the target
// geodesic(q1, q2) = theta. With probability `occlusion_probability` one randomly chosen side of
// the pair is occluded: a fraction ~ U[min_fraction, max_fraction] of its surface is cut away
// (engine/geometry occlude(), plane or visible-side), sampled densely enough that the cloud still
// has N points. Then both clouds get xyz jitter and a shuffle. Clouds are in metres in the world
// frame; the encoder centres and scales them itself.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "engine/assets/objects.h"
#include "engine/core/config.h"
#include "engine/core/rng.h"
#include "engine/geometry/point_cloud.h"

namespace reorient::learn {

struct OcclusionConfig {
  double min_fraction = 0.2;  ///< fraction of the points an occlusion removes, lower bound
  double max_fraction = 0.5;
  OcclusionMode mode = OcclusionMode::kPlane;

  template <class V>
  void visit(V& v) {
    v("min_fraction", min_fraction, "smallest fraction of the cloud an occlusion removes",
      Rule().ge(0).lt(1));
    v("max_fraction", max_fraction, "largest fraction of the cloud an occlusion removes",
      Rule().ge(0).lt(1));
    v("mode", mode,
      "plane: cut beyond a random plane; visible_side: keep what a random camera sees");
  }
  void validate(const std::string& path) const {
    if (max_fraction < min_fraction)
      throw ConfigError(path + ".max_fraction", "must be >= min_fraction");
  }
};

struct AugmentConfig {
  double jitter_sigma = 0.001;  ///< metres
  double jitter_clip = 0.005;   ///< metres
  bool shuffle = true;

  template <class V>
  void visit(V& v) {
    v("jitter_sigma", jitter_sigma, "std of the Gaussian xyz jitter (m)", Rule().ge(0));
    v("jitter_clip", jitter_clip, "jitter clip per component (m); 0 = no clip", Rule().ge(0));
    v("shuffle", shuffle, "shuffle the points of every cloud");
  }
};

/// A batch of B pairs.
struct PairBatch {
  torch::Tensor clouds1;  ///< (B, N, 6) float32, metres + rgb in [0, 1]
  torch::Tensor clouds2;  ///< (B, N, 6)
  torch::Tensor angle;    ///< (B) float32, geodesic(q1, q2) in rad
  torch::Tensor q1, q2;   ///< (B, 4) float64 wxyz
  std::vector<int> object;    ///< index into the sampler's objects
  std::vector<int> occluded;  ///< 0 none, 1 first cloud, 2 second cloud
};

/// What one pair should be.
struct PairPlan {
  int object = 0;
  int bin = 0;
  bool occlude = false;
};

class PairSampler {
 public:
  /// `objects` must outlive the sampler.
  PairSampler(std::vector<const ObjectModel*> objects, int num_points, int angle_bins,
              OcclusionConfig occlusion, AugmentConfig augment);

  /// The plan of one epoch: `pairs_per_object` pairs per object spread evenly over the angle
  /// bins, each occluded with `occlusion_probability`, in a random order. Deterministic for rng.
  std::vector<PairPlan> epoch_plan(int pairs_per_object, double occlusion_probability,
                                   Rng& rng) const;

  /// Builds the pairs plans[begin, end). Pair i uses the stream base.split(i): the batch is
  /// identical whatever the thread count (pairs are generated in parallel).
  PairBatch make_batch(const std::vector<PairPlan>& plans, std::size_t begin, std::size_t end,
                       const Rng& base) const;

  int num_points() const { return num_points_; }
  int angle_bins() const { return angle_bins_; }
  std::size_t num_objects() const { return objects_.size(); }
  const ObjectModel& object(std::size_t i) const { return *objects_[i]; }

 private:
  std::vector<const ObjectModel*> objects_;
  int num_points_;
  int angle_bins_;
  OcclusionConfig occlusion_;
  AugmentConfig augment_;
};

}  // namespace reorient::learn
