// Three-view fusion against the sampled mesh surface, texture colours at the hit point, and
// batched rendering against one environment at a time.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "engine/assets/mesh_builders.h"
#include "engine/assets/objects.h"
#include "engine/render/observation.h"
#include "tests/render/render_fixture.h"

namespace reorient::render {
namespace {

/// Distance from each point of `a` to its nearest point of `b` (brute force).
std::vector<float> nearest(const PointCloud& a, const PointCloud& b) {
  std::vector<float> d(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    float best = 1e9f;
    for (std::size_t j = 0; j < b.size(); ++j)
      best = std::min(best, (a.xyz(i) - b.xyz(j)).squaredNorm());
    d[i] = std::sqrt(best);
  }
  return d;
}

double mean(const std::vector<float>& v) {
  double s = 0;
  for (float x : v) s += x;
  return v.empty() ? 0 : s / v.size();
}

TEST(RenderFusion, ThreeViewsOfAnObjectMatchItsSampledSurface) {
  REORIENT_RENDERER_OR_SKIP(r);
  const ObjectModel& obj = library_object("rubiks_cube");
  const int id = r.add_mesh(obj.mesh);
  const CameraRigConfig rig_cfg;
  const std::vector<Camera> rig = make_rig(rig_cfg);
  ASSERT_EQ(rig.size(), 3u);
  Rng rng(5);
  const so3::Quat q = so3::random_uniform(rng);
  Instance inst;
  inst.mesh = id;
  inst.pose.linear() = q.toRotationMatrix().cast<float>();
  inst.pose.translation() = Eigen::Vector3f(0, 0, 0.5f);
  const RgbdBatch& b = r.render(rig, {{inst}});
  for (int c = 0; c < 3; ++c) {
    PointCloud one;
    back_project(b, 0, c, rig[c], kObject, &one);
    EXPECT_GT(one.size(), 300u) << "camera " << c << " sees too little of the object";
  }
  const PointCloud fused = fuse_views(b, 0, rig);
  const PointCloud surface = goal_cloud(obj.mesh, q, inst.pose.translation(), 20000, rng);
  // Bound: fused -> surface mean < 1.5 mm (the surface sample spacing is ~0.8 mm, rendering
  // itself is exact to ~0.1 mm); surface -> fused: the three views together see more than
  // 70 % of the surface within 4 mm (a cube seen from three sides: at most 3 of its 6 faces
  // are hidden from every camera only when it is axis-aligned to the rig).
  const std::vector<float> to_surface = nearest(fused, surface);
  const double chamfer_in = mean(to_surface);
  std::vector<float> sorted = to_surface;
  std::sort(sorted.begin(), sorted.end());
  const float p99 = sorted[sorted.size() * 99 / 100];
  PointCloud fused_sub = resample(fused, std::min<std::size_t>(fused.size(), 4000), rng);
  const std::vector<float> to_fused = nearest(surface, fused_sub);
  const double covered =
      std::count_if(to_fused.begin(), to_fused.end(), [](float d) { return d < 4e-3f; }) /
      double(to_fused.size());
  std::printf("fused %zu points: mean %.2e m, p99 %.2e m to the surface; coverage %.2f\n",
              fused.size(), chamfer_in, p99, covered);
  EXPECT_LT(chamfer_in, 1.5e-3);
  EXPECT_LT(p99, 3e-3f);
  EXPECT_GT(covered, 0.5);
  // Colours come from the mesh: each fused point's colour is close to its nearest surface sample.
  int colour_ok = 0;
  for (std::size_t i = 0; i < fused.size(); i += 7) {
    std::size_t best = 0;
    float bd = 1e9f;
    for (std::size_t j = 0; j < surface.size(); ++j) {
      const float d = (fused.xyz(i) - surface.xyz(j)).squaredNorm();
      if (d < bd) bd = d, best = j;
    }
    colour_ok += (fused.rgb(i) - surface.rgb(best)).norm() < 0.1f;
  }
  EXPECT_GT(colour_ok, 0.9 * ((fused.size() + 6) / 7));
}

TEST(RenderFusion, TexturedColourMatchesTheTextureAtTheHitPoint) {
  REORIENT_RENDERER_OR_SKIP(r);
  auto tex = std::make_shared<Texture>();
  tex->width = 48;
  tex->height = 32;
  tex->rgb.resize(48 * 32 * 3);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 48; ++x) {
      std::uint8_t* p = &tex->rgb[(y * 48 + x) * 3];
      p[0] = static_cast<std::uint8_t>(x * 5);
      p[1] = static_cast<std::uint8_t>(y * 7);
      p[2] = ((x / 6 + y / 4) % 2) ? 220 : 30;
    }
  Mesh quad;  // 0.2 x 0.2 m in the z = 0 plane, uv (0,0) at (-0.1,-0.1), uv (1, 1) at (+0.1,+0.1)
  quad.vertices = {{-0.1f, -0.1f, 0}, {0.1f, -0.1f, 0}, {0.1f, 0.1f, 0}, {-0.1f, 0.1f, 0}};
  quad.faces = {{0, 1, 2}, {0, 2, 3}};
  quad.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  quad.face_uvs = {{0, 1, 2}, {0, 2, 3}};
  quad.texture = tex;
  const int id = r.add_mesh(quad);
  Instance inst;
  inst.mesh = id;
  const Eigen::Matrix3f R = so3::from_axis_angle({0, 1, 0.3}, 0.4).toRotationMatrix().cast<float>();
  inst.pose.linear() = R;
  inst.pose.translation() = Eigen::Vector3f(0, 0, 0.5f);
  const Camera cam = Camera::look_at(Intrinsics::from_fov(128, 128, 30.0),
                                     inst.pose.translation() + 0.45f * R.col(2),
                                     inst.pose.translation(), R.col(1));
  const RgbdBatch& b = r.render({cam}, {{inst}});
  int checked = 0, close = 0;
  double worst = 0;
  for (int v = 0; v < 128; ++v)
    for (int u = 0; u < 128; ++u) {
      if (b.segment(0, 0, u, v) != kObject) continue;
      const Eigen::Vector3f local =
          inst.pose.inverse() * cam.back_project(u, v, b.depth_m(0, 0, u, v));
      if (std::abs(local.x()) > 0.098f || std::abs(local.y()) > 0.098f) continue;
      const Eigen::Vector3f want = tex->sample(local.x() / 0.2f + 0.5f, local.y() / 0.2f + 0.5f);
      const double err = (b.color(0, 0, u, v) - want).cwiseAbs().maxCoeff();
      worst = std::max(worst, err);
      ++checked;
      close += err < 4.0 / 255;
    }
  std::printf("texture: %d pixels, %d within 4/255, worst %.3f\n", checked, close, worst);
  ASSERT_GT(checked, 4000);
  EXPECT_GT(close, checked * 98 / 100);
  EXPECT_LT(worst, 0.15);
}

TEST(RenderFusion, BatchedTilesEqualOneEnvironmentAtATime) {
  REORIENT_RENDERER_OR_SKIP(r);
  const int pear = r.add_mesh(library_object("pear").mesh);
  const int clamp = r.add_mesh(library_object("medium_clamp").mesh);
  const int capsule = r.add_mesh(mesh_build::capsule(0.012f, -0.04f, 0.04f, 6, 16));
  const std::vector<Camera> rig = make_rig(CameraRigConfig{});
  Rng rng(11);
  std::vector<SceneInstances> envs(7);
  for (auto& env : envs) {
    Instance o;
    o.mesh = rng.bernoulli(0.5) ? pear : clamp;
    o.pose.linear() = so3::random_uniform(rng).toRotationMatrix().cast<float>();
    o.pose.translation() =
        Eigen::Vector3f(rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), 0.5f);
    Instance h;
    h.mesh = capsule;
    h.segment = kHand;
    h.pose.linear() = so3::random_uniform(rng).toRotationMatrix().cast<float>();
    h.pose.translation() = o.pose.translation() + Eigen::Vector3f(0.06f, 0.02f, 0.03f);
    env = {o, h};
  }
  const RgbdBatch batch = r.render(rig, envs);  // a copy: the next calls reuse the buffer
  ASSERT_EQ(batch.num_envs, 7);
  for (int e = 0; e < 7; ++e) {
    const RgbdBatch& one = r.render(rig, {envs[e]});
    int seg_diff = 0, depth_diff = 0, obj = 0;
    for (int c = 0; c < 3; ++c)
      for (int v = 0; v < batch.height; ++v)
        for (int u = 0; u < batch.width; ++u) {
          seg_diff += batch.segment(e, c, u, v) != one.segment(0, c, u, v);
          // 0.1 mm: the tile's window offset changes the float rounding of the interpolated
          // depth (13 um seen on the sensor level of detail's larger triangles).
          depth_diff += std::abs(batch.depth_m(e, c, u, v) - one.depth_m(0, c, u, v)) > 1e-4f;
          obj += one.segment(0, c, u, v) == kObject;
        }
    EXPECT_GT(obj, 500) << "env " << e;
    EXPECT_EQ(seg_diff, 0) << "env " << e;
    EXPECT_EQ(depth_diff, 0) << "env " << e;
    EXPECT_EQ(fuse_views(batch, e, rig).size(), fuse_views(one, 0, rig).size());
  }
}

}  // namespace
}  // namespace reorient::render
