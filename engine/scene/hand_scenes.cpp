#include "engine/scene/hand_scenes.h"

#include "engine/assets/shadow_hand.h"
#include "engine/core/error.h"

namespace reorient {

HandScenes::HandScenes(const std::vector<std::string>& objects, std::uint64_t seed,
                       const Eigen::Vector3d& rig_target, int settle_steps, double action_range,
                       render::Renderer* renderer)
    : objects_(objects), settle_steps_(settle_steps), action_range_(action_range) {
  if (objects.empty()) throw std::invalid_argument("HandScenes: no objects");
  for (std::size_t k = 0; k < objects.size(); ++k) {
    TaskConfig tc;
    tc.object = objects[k];
    tc.object_reset_rotation = ResetRotation::kUniform;
    tasks_.push_back(std::make_unique<ReorientTask>(tc));
    envs_.push_back(std::make_unique<EnvData>(*tasks_.back(), seed * 1000 + k));
  }
  hand_mesh_ = renderer->add_parts(hand_link_meshes(tasks_[0]->hand()));
  shift_ = Eigen::Translation3d(rig_target - tasks_[0]->p_ref());
}

HandScenes::Scene HandScenes::sample(int k, int object_mesh, Rng& rng) {
  const ReorientTask& task = *tasks_[k];
  EnvData& env = *envs_[k];
  constexpr int kTries = 20;
  std::vector<float> action(task.hand().num_actuated());
  for (int attempt = 0;; ++attempt) {
    if (attempt == kTries)
      throw RunError("the " + objects_[k] + " fell off the hand in " + std::to_string(kTries) +
                     " tries of " + std::to_string(settle_steps_) +
                     " steps; lower occluders.hand_action_range or hand_settle_steps");
    env.reset(task);
    for (float& a : action) a = static_cast<float>(rng.uniform(-action_range_, action_range_));
    bool fell = false;
    for (int s = 0; s < settle_steps_ && !fell; ++s)
      fell = env.step(task, action.data()).terminated;
    if (!fell) break;
    ++retries_;
  }
  const EnvData::Poses poses = env.poses();
  Scene out;
  render::Instance o;
  o.mesh = object_mesh;
  o.pose = (shift_ * poses.object).cast<float>();
  o.scale = static_cast<float>(env.object_scale());
  out.instances.push_back(o);
  render::Instance h;  // the 24 links in one draw
  h.mesh = hand_mesh_;
  h.segment = render::kHand;
  h.pose = shift_.cast<float>();
  for (const Eigen::Isometry3d& link : poses.links) h.part_poses.push_back(link.cast<float>());
  out.instances.push_back(h);
  out.orientation = so3::Quat(poses.object.rotation()).normalized();
  out.position = o.pose.translation();
  out.scale = o.scale;
  return out;
}

}  // namespace reorient
