// Scenes of library objects held by the simulated Shadow Hand, for the sensor cameras:
// dataset.render's "hand" occluders and `bench render --scene hand`.
//
// One reorientation task and one env per object. A sample resets the task with a uniformly
// random object orientation, holds random joint targets (actions uniform in [-r, r]^20) for
// `settle_steps` policy steps while the object lands and settles in the palm (a try in which it
// falls off is drawn again, 20 at most, then a RunError), and returns the object and the hand
// (one mesh of 24 link parts, segment hand) where the simulator put them, shifted so that the
// task's in-hand point p_ref sits at `rig_target`.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "engine/geometry/so3.h"
#include "engine/render/renderer.h"
#include "engine/sim/reorient_env.h"

namespace reorient {

class HandScenes {
 public:
  /// Adds the hand's link meshes to `renderer` (which must outlive this).
  HandScenes(const std::vector<std::string>& objects, std::uint64_t seed,
             const Eigen::Vector3d& rig_target, int settle_steps, double action_range,
             render::Renderer* renderer);

  struct Scene {
    render::SceneInstances instances;  ///< the object, then the hand (24 link parts)
    so3::Quat orientation;             ///< object -> world
    Eigen::Vector3f position;          ///< object origin (world, after the shift)
    float scale = 1.f;
  };
  /// Object k in the hand; `object_mesh` is its renderer id.
  Scene sample(int k, int object_mesh, Rng& rng);

  /// The simulator state behind object k's last sample (for timing physics steps).
  EnvData& env(int k) { return *envs_[k]; }
  const ReorientTask& task(int k) const { return *tasks_[k]; }
  /// Tries drawn again because the object fell off.
  int retries() const { return retries_; }

 private:
  std::vector<std::string> objects_;
  int settle_steps_;
  double action_range_;
  std::vector<std::unique_ptr<ReorientTask>> tasks_;
  std::vector<std::unique_ptr<EnvData>> envs_;
  int hand_mesh_ = -1;  ///< the links as one mesh of parts
  Eigen::Isometry3d shift_ = Eigen::Isometry3d::Identity();
  int retries_ = 0;
};

}  // namespace reorient
