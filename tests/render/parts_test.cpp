// Meshes of parts (Renderer::add_parts): one draw that poses each part like a separate mesh.
#include <gtest/gtest.h>

#include "engine/assets/mesh_builders.h"
#include "engine/geometry/so3.h"
#include "tests/render/render_fixture.h"
#include "tests/expect_error.h"
#include "tests/textured.h"

namespace reorient::render {
namespace {

Eigen::Isometry3f pose(const Eigen::Vector3f& axis, double angle, const Eigen::Vector3f& t) {
  Eigen::Isometry3f p = Eigen::Isometry3f::Identity();
  p.linear() = so3::from_axis_angle(axis.cast<double>(), angle).toRotationMatrix().cast<float>();
  p.translation() = t;
  return p;
}

TEST(RenderParts, OneDrawPosesEachPartLikeASeparateMesh) {
  REORIENT_RENDERER_OR_SKIP(shared);
  (void)shared;
  Renderer r(shared_gl.context.get(), RendererOptions{0.0});  // full meshes: exact comparison
  const std::vector<Mesh> parts = {mesh_build::box({0.03f, 0.02f, 0.05f}),
                                   mesh_build::capsule(0.01f, -0.03f, 0.03f, 6, 16),
                                   mesh_build::ellipsoid({0.02f, 0.02f, 0.02f}, 12, 24)};
  const int whole = r.add_parts(parts);
  std::vector<int> single;
  for (const Mesh& m : parts) single.push_back(r.add_mesh(m));
  const int ball = r.add_mesh(mesh_build::ellipsoid({0.015f, 0.015f, 0.015f}, 12, 24));
  EXPECT_EQ(r.sensor_faces(whole),
            parts[0].faces.size() + parts[1].faces.size() + parts[2].faces.size());

  const Eigen::Isometry3f base = pose({0, 0, 1}, 0.4, {0.01f, 0, 0.5f});
  const std::vector<Eigen::Isometry3f> local = {pose({1, 0, 0}, 0.3, {0.02f, 0, 0}),
                                                pose({0, 1, 0}, 1.1, {0.04f, 0.02f, 0.01f}),
                                                pose({1, 1, 0}, 0.7, {-0.03f, -0.03f, 0.03f})};
  Instance together;
  together.mesh = whole;
  together.segment = kHand;
  together.pose = base;
  together.part_poses.assign(local.begin(), local.end());
  // A plain mesh drawn after the parts must not inherit a part pose.
  Instance plain;
  plain.mesh = ball;
  plain.pose = pose({0, 0, 1}, 0, {0.0f, 0.05f, 0.53f});
  SceneInstances apart;
  for (int i = 0; i < 3; ++i) {
    Instance s;
    s.mesh = single[i];
    s.segment = kHand;
    s.pose = base * local[i];
    apart.push_back(s);
  }
  apart.push_back(plain);
  const std::vector<Camera> rig = make_rig(CameraRigConfig{});
  const RgbdBatch a = r.render(rig, {{together, plain}});
  const RgbdBatch& b = r.render(rig, {apart});
  int hand = 0, object = 0, seg_diff = 0, depth_diff = 0;
  for (int c = 0; c < 3; ++c)
    for (int v = 0; v < a.height; ++v)
      for (int u = 0; u < a.width; ++u) {
        hand += b.segment(0, c, u, v) == kHand;
        object += b.segment(0, c, u, v) == kObject;
        seg_diff += a.segment(0, c, u, v) != b.segment(0, c, u, v);
        depth_diff += std::abs(a.depth_m(0, c, u, v) - b.depth_m(0, c, u, v)) > 1e-4f;
      }
  EXPECT_GT(hand, 1000);
  EXPECT_GT(object, 100);
  EXPECT_LE(seg_diff, 2) << "the parts are posed differently from the separate meshes";
  EXPECT_LE(depth_diff, 2);
}

TEST(RenderParts, BadPartsAndPosesAreNamed) {
  REORIENT_RENDERER_OR_SKIP(r);
  const Mesh box = mesh_build::box({0.01f, 0.01f, 0.01f});
  reorient::testing::expect_error([&] { r.add_parts({}); }, "no parts");
  const std::vector<Mesh> too_many(Renderer::kMaxParts + 1, box);
  reorient::testing::expect_error([&] { r.add_parts(too_many); }, "at most 32");
  const Mesh textured = reorient::testing::with_flat_texture(box, 1, 2, 3);
  reorient::testing::expect_error([&] { r.add_parts({box, textured}); }, "part 1 is textured");
  const int two = r.add_parts({box, box});
  const int one = r.add_mesh(box);
  const std::vector<Camera> rig = make_rig(CameraRigConfig{});
  Instance i;
  i.mesh = two;
  i.part_poses.resize(1, Eigen::Isometry3f::Identity());
  reorient::testing::expect_error([&] { r.render(rig, {{i}}); },
                                  "has 2 parts but the instance 1 part poses");
  i.mesh = one;
  reorient::testing::expect_error([&] { r.render_frame(rig[0], {i}); },
                                  "has 0 parts but the instance 1");
}

}  // namespace
}  // namespace reorient::render
