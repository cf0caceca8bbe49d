#include "engine/scene/sim_viewer.h"

#include <exception>
#include <vector>

#include "engine/assets/objects.h"
#include "engine/assets/shadow_hand.h"
#include "engine/core/fs.h"
#include "engine/render/egl_context.h"
#include "engine/render/renderer.h"

namespace reorient {

struct SimViewer::Impl {
  SimViewerConfig config;
  Eigen::Vector3d p_ref;
  std::unique_ptr<render::EglContext> gl;
  std::unique_ptr<render::Renderer> renderer;
  render::Camera camera;
  std::vector<int> link_meshes;  // one per hand link
  int object_mesh = -1;
  render::FrameFormat format = render::FrameFormat::kJpeg;

  render::SceneInstances scene(const EnvData& env) const {
    const EnvData::Poses poses = env.poses();
    render::SceneInstances s;
    s.reserve(link_meshes.size() + 2);
    for (std::size_t i = 0; i < link_meshes.size() && i < poses.links.size(); ++i) {
      render::Instance h;
      h.mesh = link_meshes[i];
      h.pose = poses.links[i].cast<float>();
      h.segment = render::kHand;
      s.push_back(h);
    }
    render::Instance o;
    o.mesh = object_mesh;
    o.pose = poses.object.cast<float>();
    o.scale = static_cast<float>(env.object_scale());
    s.push_back(o);
    if (config.show_goal) {
      render::Instance g = o;
      g.pose = Eigen::Isometry3f::Identity();
      g.pose.translate(Eigen::Vector3d(p_ref + Eigen::Vector3d(config.goal_offset[0],
                                                              config.goal_offset[1],
                                                              config.goal_offset[2]))
                           .cast<float>());
      g.pose.rotate(poses.goal.cast<float>());
      g.scale = static_cast<float>(config.goal_scale * env.object_scale());
      g.segment = 3;  // not the object: a marker
      s.push_back(g);
    }
    return s;
  }
};

std::unique_ptr<SimViewer> SimViewer::create(const ReorientTask& task,
                                             const SimViewerConfig& config, RunContext& ctx) {
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  impl->p_ref = task.p_ref();
  try {
    impl->format = config.format;
    impl->gl = render::EglContext::create();
    impl->renderer = std::make_unique<render::Renderer>(impl->gl.get());
    for (const Mesh& m : hand_link_meshes(task.hand()))
      impl->link_meshes.push_back(impl->renderer->add_mesh(m));
    impl->object_mesh = impl->renderer->add_mesh(library_object(task.config().object).mesh);
  } catch (const std::exception& e) {
    ctx.log(std::string("warning: frames disabled, no renderer (EGL unavailable?): ") + e.what());
    return nullptr;
  }
  std::unique_ptr<SimViewer> v(new SimViewer());
  v->description_ = "EGL " + impl->gl->platform() + ": " + impl->gl->renderer();
  v->impl_ = std::move(impl);
  v->set_offset(config.offset);
  return v;
}

void SimViewer::set_offset(const std::array<double, 3>& offset) {
  const SimViewerConfig& c = impl_->config;
  const Eigen::Vector3f target = impl_->p_ref.cast<float>();
  const Eigen::Vector3f eye =
      target + Eigen::Vector3f(float(offset[0]), float(offset[1]), float(offset[2]));
  impl_->camera = render::Camera::look_at(
      render::Intrinsics::from_fov(c.width, c.height, c.fov_y_deg), eye, target);
  impl_->camera.near_m = 0.02f;
  impl_->camera.far_m = 10.f;
}

SimViewer::~SimViewer() = default;

cv::Mat SimViewer::render(const EnvData& env) {
  impl_->gl->make_current();
  return impl_->renderer->render_frame(impl_->camera, impl_->scene(env));
}

Snapshot SimViewer::snapshot(const EnvData& env, const std::string& name, std::int64_t step) {
  Snapshot s;
  s.kind = Snapshot::Kind::kFrame;
  s.name = name;
  s.step = step;
  s.mime = impl_->format == render::FrameFormat::kPng ? "image/png" : "image/jpeg";
  s.bytes = render::encode_frame(render(env), impl_->format, impl_->config.jpeg_quality);
  return s;
}

void SimViewer::write_png(const EnvData& env, const std::filesystem::path& path) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  write_file_atomic(path, render::encode_frame(render(env), render::FrameFormat::kPng));
}

}  // namespace reorient
