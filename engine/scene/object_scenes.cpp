#include "engine/scene/object_scenes.h"

#include "engine/assets/mesh_builders.h"
#include "engine/assets/objects.h"

namespace reorient {

ObjectScenes::ObjectScenes(const std::vector<std::string>& objects,
                           const OccluderConfig& occluders, const render::CameraRigConfig& rig,
                           std::uint64_t seed, render::Renderer* renderer)
    : objects_(objects),
      occluders_(occluders),
      rig_(render::make_rig(rig)),
      target_(static_cast<float>(rig.target[0]), static_cast<float>(rig.target[1]),
              static_cast<float>(rig.target[2])) {
  for (const auto& name : objects) object_meshes_.push_back(renderer->add_mesh(library_object(name).mesh));
  Mesh capsule = mesh_build::capsule(0.01f, -0.03f, 0.03f, 6, 16);
  capsule.default_color = {0.85f, 0.7f, 0.6f};
  Mesh box = mesh_build::box({0.02f, 0.02f, 0.06f});
  box.default_color = {0.3f, 0.3f, 0.35f};
  occluder_meshes_[0] = renderer->add_mesh(capsule);
  occluder_meshes_[1] = renderer->add_mesh(box);
  if (occluders.kind == OccluderKind::kHand) {
    const Eigen::Vector3d rig_target(rig.target[0], rig.target[1], rig.target[2]);
    hand_ = std::make_unique<HandScenes>(objects, seed, rig_target, occluders.hand_settle_steps,
                                         occluders.hand_action_range, renderer);
  }
}

ObjectScenes::~ObjectScenes() = default;

ObjectScenes::Scene ObjectScenes::sample(int k, Rng& rng) {
  if (hand_) return hand_->sample(k, object_meshes_[k], rng);
  using render::Instance;
  Scene scene;
  scene.orientation = so3::random_uniform(rng);
  scene.position = target_;
  Instance o;
  o.mesh = object_meshes_[k];
  o.pose.linear() = scene.orientation.toRotationMatrix().cast<float>();
  o.pose.translation() = target_;
  scene.instances.push_back(o);
  for (int j = 0; j < occluders_.count; ++j) {
    // Towards a random camera, offset sideways: between that camera and the object.
    const Eigen::Vector3f to_cam = (rig_[rng.below(rig_.size())].position() - target_).normalized();
    const Eigen::Vector3f side = so3::random_axis(rng).cast<float>() * 0.03f;
    Instance h;
    h.mesh = occluder_meshes_[rng.below(2)];
    h.segment = render::kHand;
    h.scale = static_cast<float>(rng.uniform(occluders_.min_radius, occluders_.max_radius) / 0.01);
    h.pose.linear() = so3::random_uniform(rng).toRotationMatrix().cast<float>();
    h.pose.translation() = target_ + static_cast<float>(occluders_.distance) * to_cam + side;
    scene.instances.push_back(h);
  }
  return scene;
}

render::GoalSpec ObjectScenes::goal(int k, const Scene& scene) const {
  return render::GoalSpec{&library_object(objects_[k]).mesh, scene.orientation, scene.position,
                          scene.scale};
}

}  // namespace reorient
