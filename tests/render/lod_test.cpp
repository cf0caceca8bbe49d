// The sensor cameras' level of detail against full meshes: same images within the bound, fewer
// triangles, frames for people untouched.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "engine/assets/mesh_builders.h"
#include "engine/assets/objects.h"
#include "engine/render/observation.h"
#include "tests/render/render_fixture.h"

namespace reorient::render {
namespace {

TEST(RenderLod, SensorImagesMatchTheFullMeshesWithFewerTriangles) {
  REORIENT_RENDERER_OR_SKIP(lod);
  Renderer full(lod_gl.context.get(), RendererOptions{0.0});
  const Mesh& pear_mesh = library_object("pear").mesh;
  const Mesh capsule_mesh = mesh_build::capsule(0.012f, -0.04f, 0.04f, 6, 16);
  const int pear = lod.add_mesh(pear_mesh), capsule = lod.add_mesh(capsule_mesh);
  ASSERT_EQ(full.add_mesh(pear_mesh), 0);
  ASSERT_EQ(full.add_mesh(capsule_mesh), 1);
  EXPECT_LT(lod.sensor_faces(pear) * 2, pear_mesh.faces.size());
  EXPECT_EQ(full.sensor_faces(0), pear_mesh.faces.size());
  EXPECT_THROW(lod.sensor_faces(-1), std::invalid_argument);

  const std::vector<Camera> rig = make_rig(CameraRigConfig{});
  Rng rng(5);
  int object_pixels = 0, segment_diff = 0;
  std::vector<float> depth_diff;
  double colour_diff = 0;
  for (int trial = 0; trial < 4; ++trial) {
    Instance o;
    o.pose.linear() = so3::random_uniform(rng).toRotationMatrix().cast<float>();
    o.pose.translation() = Eigen::Vector3f(0, 0, 0.5f);
    Instance h;
    h.segment = kHand;
    h.pose.linear() = so3::random_uniform(rng).toRotationMatrix().cast<float>();
    h.pose.translation() = Eigen::Vector3f(0.05f, 0.02f, 0.52f);
    o.mesh = pear;
    h.mesh = capsule;
    const RgbdBatch coarse = lod.render(rig, {{o, h}});
    o.mesh = 0;
    h.mesh = 1;
    const RgbdBatch& fine = full.render(rig, {{o, h}});
    for (int c = 0; c < 3; ++c)
      for (int v = 0; v < fine.height; ++v)
        for (int u = 0; u < fine.width; ++u) {
          const bool a = coarse.segment(0, c, u, v) == kObject;
          const bool b = fine.segment(0, c, u, v) == kObject;
          object_pixels += b;
          segment_diff += a != b;
          if (a && b) {
            depth_diff.push_back(std::abs(coarse.depth_m(0, c, u, v) - fine.depth_m(0, c, u, v)));
            colour_diff += (coarse.color(0, c, u, v) - fine.color(0, c, u, v)).cwiseAbs().mean();
          }
        }
  }
  ASSERT_GT(object_pixels, 4000);
  std::sort(depth_diff.begin(), depth_diff.end());
  const float median = depth_diff[depth_diff.size() / 2];
  const float p99 = depth_diff[depth_diff.size() * 99 / 100];
  std::printf("lod: %d object pixels, %d segment changes, depth diff median %.2e p99 %.2e m, "
              "mean colour diff %.4f\n",
              object_pixels, segment_diff, median, p99, colour_diff / depth_diff.size());
  // Silhouette pixels may flip; the surface moves by at most the bound (0.5 mm) along its
  // normal, more along a grazing ray. Measured: 12 of 6824 pixels flip, median 0.04 mm,
  // 99th percentile 0.45 mm, colour 0.0003.
  EXPECT_LT(segment_diff, object_pixels / 100);
  EXPECT_LT(median, 1e-4f);
  EXPECT_LT(p99, 1e-3f);
  EXPECT_LT(colour_diff / depth_diff.size(), 0.02);
}

TEST(RenderLod, FramesForPeopleDrawTheFullMesh) {
  REORIENT_RENDERER_OR_SKIP(lod);
  Renderer full(lod_gl.context.get(), RendererOptions{0.0});
  const Mesh& peach = library_object("peach").mesh;
  const int a = lod.add_mesh(peach);
  const int b = full.add_mesh(peach);
  ASSERT_LT(lod.sensor_faces(a), full.sensor_faces(b));
  const Camera cam =
      Camera::look_at(Intrinsics::from_fov(160, 120, 40.0), Eigen::Vector3f(0.25f, 0.1f, 0.6f),
                      Eigen::Vector3f(0, 0, 0.5f));
  Instance i;
  i.pose.translation() = Eigen::Vector3f(0, 0, 0.5f);
  i.mesh = a;
  const cv::Mat x = lod.render_frame(cam, {i});
  i.mesh = b;
  const cv::Mat y = full.render_frame(cam, {i});
  ASSERT_EQ(x.size(), y.size());
  EXPECT_EQ(cv::norm(x, y, cv::NORM_INF), 0.0);
}

TEST(RenderLod, ANegativeBoundIsNamed) {
  REORIENT_RENDERER_OR_SKIP(r);
  (void)r;
  try {
    Renderer bad(r_gl.context.get(), RendererOptions{-1.0});
    ADD_FAILURE() << "no error for a negative level-of-detail bound";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sensor_lod_error_m"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace reorient::render
