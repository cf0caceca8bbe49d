#include "engine/scene/vision_observer.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cstring>
#include <sstream>

#include "engine/assets/objects.h"
#include "engine/assets/shadow_hand.h"
#include "engine/core/error.h"
#include "engine/core/timer.h"
#include "engine/nn/threads.h"
#include "engine/render/egl_context.h"
#include "engine/render/observation.h"
#include "engine/render/renderer.h"
#include "engine/scene/point_sensor.h"

namespace reorient {

/// One of the two back-ends: the CPU point sensor, or the EGL renderer with the object and the
/// hand (one mesh of 24 parts) uploaded.
struct VisionObserver::Sensor {
  std::unique_ptr<PointSensor> points;
  std::unique_ptr<render::EglContext> gl;
  std::unique_ptr<render::Renderer> renderer;
  int object_mesh = -1, hand_mesh = -1;
  std::string description;
};

VisionObserver::VisionObserver(const ReorientTask& task, int num_envs, const VisionConfig& config,
                               std::uint64_t seed, const std::string& path)
    : config_(config) {
  config_.rig.validate(path + ".rig");
  if (config_.num_points <= 0)
    throw ConfigError(path + ".num_points", "must be resolved to a positive row count");
  if (num_envs <= 0) throw std::invalid_argument("VisionObserver: no envs");
  cameras_ = render::make_rig(config_.rig);
  const Eigen::Vector3d target(config_.rig.target[0], config_.rig.target[1],
                               config_.rig.target[2]);
  shift_ = Eigen::Isometry3f(Eigen::Translation3f((target - task.p_ref()).cast<float>()));
  object_mesh_ = &library_object(task.config().object).mesh;
  const std::vector<Mesh> links = hand_link_meshes(task.hand());
  sensor_ = std::make_unique<Sensor>();
  if (config_.sensor == SensorKind::kPoints) {
    PointSensor::Options o;
    o.spacing_m = config_.point_spacing_m;
    o.hand_spacing_m = config_.hand_point_spacing_m;
    o.hand_cell = config_.hand_depth_cell;
    sensor_->points = std::make_unique<PointSensor>(cameras_, *object_mesh_, links, o,
                                                    seed ^ 0x5e50ULL);
    auto mm = [](double m) {
      std::ostringstream os;
      os << m * 1000;
      return os.str();
    };
    sensor_->description =
        "points sensor: " + std::to_string(sensor_->points->object_samples()) +
        " object samples at " + mm(o.spacing_m) + " mm, " +
        std::to_string(sensor_->points->hand_samples()) + " hand samples at " +
        mm(o.hand_spacing_m) + " mm in " + std::to_string(o.hand_cell) + "x" +
        std::to_string(o.hand_cell) + " pixel cells";
  } else {
    try {
      sensor_->gl = render::EglContext::create();
    } catch (const std::exception& e) {
      throw RunError(std::string("vision sensor \"render\" needs EGL: ") + e.what() +
                     "; use sensor \"points\" on a machine without it");
    }
    sensor_->renderer = std::make_unique<render::Renderer>(sensor_->gl.get());
    sensor_->object_mesh = sensor_->renderer->add_mesh(*object_mesh_);
    sensor_->hand_mesh = sensor_->renderer->add_parts(links);
    sensor_->description = "render sensor: EGL " + sensor_->gl->platform() + ", " +
                           sensor_->gl->renderer();
  }
  const Rng root(seed);
  for (int e = 0; e < num_envs; ++e) {
    rng_current_.push_back(root.split(2 * static_cast<std::uint64_t>(e)));
    rng_goal_.push_back(root.split(2 * static_cast<std::uint64_t>(e) + 1));
  }
  goal_of_.assign(num_envs, Eigen::Quaterniond(0, 0, 0, 0));
  version_.assign(num_envs, -1);
  goal_cloud_.resize(num_envs);
  goal_centroid_.assign(num_envs, Eigen::Vector3f::Zero());
}

VisionObserver::~VisionObserver() = default;

std::string VisionObserver::description() const { return sensor_->description; }

std::vector<PointCloud> VisionObserver::sense(const std::vector<const EnvData*>& envs,
                                              const std::vector<EnvData::Poses>& poses) {
  const int E = static_cast<int>(envs.size());
  std::vector<PointCloud> fused(E);
  auto object_pose = [&](int e) { return shift_ * poses[e].object.cast<float>(); };
  if (sensor_->points) {
    // Envs are taken one at a time (their cost varies with how much of the hand is in view);
    // a workspace per thread.
    struct ThreadSpace {
      PointSensor::Workspace ws;
      std::vector<Eigen::Isometry3f> links;
    };
    std::vector<ThreadSpace> spaces(static_cast<std::size_t>(std::max(1, at::get_num_threads())));
    nn::parallel_for_dynamic(E, [&](std::int64_t e) {
      ThreadSpace& t = spaces[static_cast<std::size_t>(at::get_thread_num()) % spaces.size()];
      t.links.clear();
      for (const auto& l : poses[e].links) t.links.push_back(shift_ * l.cast<float>());
      sensor_->points->sense(object_pose(static_cast<int>(e)),
                             static_cast<float>(envs[e]->object_scale()), t.links, &t.ws,
                             &fused[e]);
    });
  } else {
    std::vector<render::SceneInstances> scenes(E);
    for (int e = 0; e < E; ++e) {
      render::Instance o;
      o.mesh = sensor_->object_mesh;
      o.pose = object_pose(e);
      o.scale = static_cast<float>(envs[e]->object_scale());
      render::Instance h;
      h.mesh = sensor_->hand_mesh;
      h.segment = render::kHand;
      h.pose = shift_;
      for (const auto& l : poses[e].links) h.part_poses.push_back(l.cast<float>());
      scenes[e] = {o, h};
    }
    const render::RgbdBatch& batch = sensor_->renderer->render(cameras_, scenes);
    at::parallel_for(0, E, 1, [&](std::int64_t b, std::int64_t end) {
      for (std::int64_t e = b; e < end; ++e)
        fused[e] = render::fuse_views(batch, static_cast<int>(e), cameras_);
    });
  }
  return fused;
}

std::vector<PointCloud> VisionObserver::fused(const std::vector<const EnvData*>& envs) {
  std::vector<EnvData::Poses> poses;
  for (const EnvData* e : envs) poses.push_back(e->poses());
  return sense(envs, poses);
}

VisionBatch VisionObserver::observe(const std::vector<const EnvData*>& envs) {
  const int E = static_cast<int>(envs.size());
  if (E != static_cast<int>(rng_current_.size()))
    throw std::invalid_argument("VisionObserver::observe: " + std::to_string(E) +
                                " envs, built for " + std::to_string(rng_current_.size()));
  const int N = config_.num_points;
  Stopwatch sw;
  // 1. Poses in the rig frame.
  std::vector<EnvData::Poses> poses(E);
  at::parallel_for(0, E, 1, [&](std::int64_t b, std::int64_t e) {
    for (std::int64_t i = b; i < e; ++i) poses[i] = envs[i]->poses();
  });

  // 2. Goal clouds: drawn again only for the envs whose goal changed.
  std::vector<int> redraw;
  for (int e = 0; e < E; ++e)
    if (poses[e].goal.coeffs() != goal_of_[e].coeffs() ||
        goal_cloud_[e].size() != static_cast<std::size_t>(N))
      redraw.push_back(e);
  const Eigen::Vector3f target(config_.rig.target[0], config_.rig.target[1],
                               config_.rig.target[2]);
  at::parallel_for(0, static_cast<std::int64_t>(redraw.size()), 1,
                   [&](std::int64_t b, std::int64_t end) {
                     for (std::int64_t k = b; k < end; ++k) {
                       const int e = redraw[k];
                       goal_of_[e] = poses[e].goal;
                       goal_cloud_[e] = render::goal_cloud(
                           *object_mesh_, poses[e].goal.normalized(),
                           target, N, rng_goal_[e], static_cast<float>(envs[e]->object_scale()));
                       goal_centroid_[e] = centroid(goal_cloud_[e]);
                       ++version_[e];
                     }
                   });
  timers_.goals_drawn += static_cast<long>(redraw.size());
  timers_.goal += sw.lap();

  // 3. The fused current clouds.
  const std::vector<PointCloud> fused = sense(envs, poses);
  timers_.sensor += sw.lap();

  // 4. Resampling, jitter, shuffling; the tensors.
  VisionBatch out;
  out.current = torch::empty({E, N, 6}, torch::kFloat32);
  out.current_mask = torch::empty({E, N}, torch::kUInt8);
  out.current_centroid = torch::zeros({E, 3}, torch::kFloat32);
  out.goal = torch::empty({E, N, 6}, torch::kFloat32);
  out.goal_centroid = torch::empty({E, 3}, torch::kFloat32);
  out.goal_version = torch::empty({E}, torch::kInt64);
  out.visible = torch::empty({E}, torch::kInt32);
  float* cur = out.current.data_ptr<float>();
  std::uint8_t* mask = out.current_mask.data_ptr<std::uint8_t>();
  float* cc = out.current_centroid.data_ptr<float>();
  float* goal = out.goal.data_ptr<float>();
  float* gc = out.goal_centroid.data_ptr<float>();
  std::int64_t* ver = out.goal_version.data_ptr<std::int64_t>();
  std::int32_t* vis = out.visible.data_ptr<std::int32_t>();
  at::parallel_for(0, E, 1, [&](std::int64_t b, std::int64_t end) {
    for (std::int64_t e = b; e < end; ++e) {
      const render::MaskedCloud m =
          render::resample_with_mask(fused[e], N, config_.jitter_sigma, config_.jitter_clip,
                                     config_.shuffle, rng_current_[e]);
      std::memcpy(cur + e * N * 6, m.cloud.data(), sizeof(float) * N * 6);
      std::memcpy(mask + e * N, m.mask.data(), N);
      if (m.visible > 0) {
        Eigen::Vector3f s = Eigen::Vector3f::Zero();
        for (std::size_t i = 0; i < m.visible; ++i) s += m.cloud.xyz(i);
        Eigen::Map<Eigen::Vector3f>(cc + e * 3) = s / static_cast<float>(m.visible);
      }
      std::memcpy(goal + e * N * 6, goal_cloud_[e].data(), sizeof(float) * N * 6);
      Eigen::Map<Eigen::Vector3f>(gc + e * 3) = goal_centroid_[e];
      ver[e] = version_[e];
      vis[e] = static_cast<std::int32_t>(fused[e].size());
    }
  });
  timers_.resample += sw.lap();
  ++timers_.batches;
  return out;
}

}  // namespace reorient
