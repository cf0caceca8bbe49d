#include "engine/render/observation.h"

#include <stdexcept>

#include "engine/core/timer.h"

namespace reorient::render {

void back_project(const RgbdBatch& batch, int env, int cam, const Camera& camera,
                  std::uint8_t segment, PointCloud* out) {
  if (env < 0 || env >= batch.num_envs || cam < 0 || cam >= batch.num_cameras)
    throw std::out_of_range("back_project: env/camera outside the batch");
  if (camera.intrinsics.width != batch.width || camera.intrinsics.height != batch.height)
    throw std::invalid_argument("back_project: camera resolution differs from the batch");
  const Eigen::Matrix3f R = camera.world_from_camera.linear();
  const Eigen::Vector3f t = camera.world_from_camera.translation();
  const Intrinsics& k = camera.intrinsics;
  const float ifx = 1.f / k.fx, ify = 1.f / k.fy;
  for (int v = 0; v < batch.height; ++v) {
    const std::size_t row = batch.index(env, cam, 0, v);
    for (int u = 0; u < batch.width; ++u) {
      const std::size_t i = row + u;
      const std::uint8_t* px = &batch.rgba[i * 4];
      const float z = batch.depth[i];
      if (px[3] != segment || !(z > 0)) continue;
      const Eigen::Vector3f pc((u + 0.5f - k.cx) * z * ifx, (v + 0.5f - k.cy) * z * ify, z);
      out->push_back(R * pc + t, Eigen::Vector3f(px[0], px[1], px[2]) / 255.f);
    }
  }
}

PointCloud fuse_views(const RgbdBatch& batch, int env, const std::vector<Camera>& cameras,
                      std::uint8_t segment) {
  if (static_cast<int>(cameras.size()) != batch.num_cameras)
    throw std::invalid_argument("fuse_views: " + std::to_string(cameras.size()) +
                                " cameras for a batch of " + std::to_string(batch.num_cameras));
  PointCloud out;
  for (int c = 0; c < batch.num_cameras; ++c)
    back_project(batch, env, c, cameras[c], segment, &out);
  return out;
}

MaskedCloud resample_with_mask(const PointCloud& points, std::size_t n, double jitter_sigma,
                               double jitter_clip, bool shuffle_points, Rng& rng) {
  if (n == 0) throw std::invalid_argument("resample_with_mask: n must be positive");
  MaskedCloud out;
  out.mask.assign(n, 0);
  const std::size_t m = points.size();
  if (m == 0) {
    out.cloud = PointCloud(n);
    return out;
  }
  PointCloud valid;
  if (m >= n) {
    valid = resample(points, n, rng);  // a subset without replacement
  } else {
    valid = points;
  }
  if (jitter_sigma > 0)
    jitter(&valid, static_cast<float>(jitter_sigma), static_cast<float>(jitter_clip), rng);
  if (shuffle_points) shuffle(&valid, rng);
  out.visible = valid.size();
  out.cloud = PointCloud(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t src = i < out.visible ? i : rng.below(out.visible);
    std::copy(valid.point(src), valid.point(src) + PointCloud::kStride, out.cloud.point(i));
    out.mask[i] = i < out.visible ? 1 : 0;
  }
  return out;
}

PointCloud goal_cloud(const Mesh& mesh, const so3::Quat& goal, const Eigen::Vector3f& position,
                      std::size_t points, Rng& rng, float scale) {
  PointCloud c = sample_surface(mesh, points, rng);
  if (scale != 1.f)
    for (std::size_t i = 0; i < c.size(); ++i) c.xyz(i) *= scale;
  rotate(&c, goal);
  translate(&c, position);
  return c;
}

std::vector<PolicyObservation> observe(Renderer* renderer, const std::vector<Camera>& rig,
                                       const std::vector<SceneInstances>& envs,
                                       const std::vector<GoalSpec>& goals,
                                       const ObservationConfig& config, Rng& rng,
                                       ObserveTimings* timings) {
  if (goals.size() != envs.size())
    throw std::invalid_argument("observe: " + std::to_string(goals.size()) + " goals for " +
                                std::to_string(envs.size()) + " environments");
  const RgbdBatch& batch = renderer->render(rig, envs);
  ObserveTimings t;
  t.draw_s = renderer->timings().draw_s;
  t.readback_s = renderer->timings().readback_s;
  std::vector<PolicyObservation> out(envs.size());
  for (std::size_t e = 0; e < envs.size(); ++e) {
    Stopwatch sw;
    const PointCloud fused = fuse_views(batch, static_cast<int>(e), rig);
    t.back_projection_s += sw.lap();
    PolicyObservation& o = out[e];
    o.current = resample_with_mask(fused, config.num_points, config.jitter_sigma,
                                   config.jitter_clip, config.shuffle, rng);
    if (o.current.visible > 0) {
      Eigen::Vector3f s = Eigen::Vector3f::Zero();
      for (std::size_t i = 0; i < o.current.visible; ++i) s += o.current.cloud.xyz(i);
      o.current_centroid = s / static_cast<float>(o.current.visible);
    }
    t.resampling_s += sw.lap();
    if (!goals[e].mesh)
      throw std::invalid_argument("observe: goal " + std::to_string(e) + " has no mesh");
    o.goal = goal_cloud(*goals[e].mesh, goals[e].orientation, goals[e].position, config.goal_points,
                        rng, goals[e].scale);
    o.goal_centroid = centroid(o.goal);
    t.goal_s += sw.lap();
  }
  if (timings) *timings = t;
  return out;
}

}  // namespace reorient::render
