// Scenes of library objects as the sensor cameras see them, for rendered datasets
// (dataset.render) and benchmarks: each sample is one object at a random orientation at the
// rig's target, partly hidden by occluders (OccluderConfig): capsules and boxes between a camera
// and the object, or the simulated Shadow Hand holding it (engine/scene/hand_scenes.h).
//
// Determinism: a sample is a function of the Rng it is given (and, for the hand, of the
// construction seed and the samples drawn before), so a dataset is a function of its seed.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/rng.h"
#include "engine/render/camera.h"
#include "engine/render/observation.h"
#include "engine/render/renderer.h"
#include "engine/scene/hand_scenes.h"

namespace reorient {

enum class OccluderKind { kPrimitives, kHand };
REORIENT_ENUM_NAMES(OccluderKind, {OccluderKind::kPrimitives, "primitives"},
                    {OccluderKind::kHand, "hand"})

/// What hides parts of the object. "primitives": capsules and boxes between the cameras and
/// the object. "hand": the simulated Shadow Hand holding it after `hand_settle_steps` policy
/// steps of random joint targets in [-r, r], with the task's in-hand point p_ref at the rig
/// target; samples then store where the object came to rest.
struct OccluderConfig {
  OccluderKind kind = OccluderKind::kPrimitives;
  int count = 3;              ///< primitives per sample
  double min_radius = 0.008;  ///< capsule radius / box half-width (m)
  double max_radius = 0.014;
  double distance = 0.07;  ///< from the object centre (m)
  int hand_settle_steps = 30;
  double hand_action_range = 0.6;

  template <class V>
  void visit(V& v) {
    v("kind", kind, "\"primitives\" (capsules and boxes) or \"hand\" (the simulated Shadow Hand)");
    v("count", count, "primitives: occluders per sample (segment = hand)", Rule().ge(0).le(16));
    v("min_radius", min_radius, "primitives: smallest occluder radius (m)", Rule().gt(0));
    v("max_radius", max_radius, "primitives: largest occluder radius (m)", Rule().gt(0));
    v("distance", distance, "primitives: distance from the object centre (m)", Rule().gt(0));
    v("hand_settle_steps", hand_settle_steps,
      "hand: policy steps (1/60 s) of random hand motion before a sample", Rule().ge(1).le(600));
    v("hand_action_range", hand_action_range,
      "hand: the random actions' range r, uniform in [-r, r] per joint", Rule().gt(0).le(1));
  }
};

class ObjectScenes {
 public:
  /// Adds the objects' meshes (and the occluders' or the hand's) to `renderer`, which must
  /// outlive this. Throws ConfigError for an unknown object.
  ObjectScenes(const std::vector<std::string>& objects, const OccluderConfig& occluders,
               const render::CameraRigConfig& rig, std::uint64_t seed,
               render::Renderer* renderer);
  ~ObjectScenes();

  using Scene = HandScenes::Scene;
  /// Object k (an index into `objects`) at a random orientation with its occluders.
  Scene sample(int k, Rng& rng);
  /// The goal of a sample: object k's canonical mesh where and as the sample shows it.
  render::GoalSpec goal(int k, const Scene& scene) const;

  int num_objects() const { return static_cast<int>(objects_.size()); }
  /// Hand scenes drawn again because the object fell off (0 for primitives).
  int hand_retries() const { return hand_ ? hand_->retries() : 0; }

 private:
  std::vector<std::string> objects_;
  OccluderConfig occluders_;
  std::vector<render::Camera> rig_;
  Eigen::Vector3f target_;
  std::vector<int> object_meshes_;
  int occluder_meshes_[2] = {-1, -1};  ///< capsule, box
  std::unique_ptr<HandScenes> hand_;
};

}  // namespace reorient
