// Rendered depth and segmentation against analytic geometry: a sphere and a plane of known pose.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/assets/mesh_builders.h"
#include "engine/render/observation.h"
#include "tests/render/render_fixture.h"

namespace reorient::render {
namespace {

constexpr float kRadius = 0.05f;

/// Distance along the unit ray d from o to the sphere (c, r), or -1 when it misses.
float ray_sphere(const Eigen::Vector3f& o, const Eigen::Vector3f& d, const Eigen::Vector3f& c,
                 float r) {
  const Eigen::Vector3f oc = o - c;
  const float b = oc.dot(d), q = oc.squaredNorm() - r * r;
  const float disc = b * b - q;
  if (disc < 0) return -1;
  return -b - std::sqrt(disc);
}

Eigen::Vector3f pixel_ray(const Camera& cam, int u, int v) {
  return (cam.world_from_camera.linear() * cam.unproject(u, v, 1.f)).normalized();
}

TEST(RenderGeometry, SpherePointsLieOnTheSurfaceAndSegmentationMatches) {
  REORIENT_RENDERER_OR_SKIP(r);
  static const int sphere =
      r.add_mesh(mesh_build::ellipsoid(Eigen::Vector3f::Constant(kRadius), 64, 128));
  const Eigen::Vector3f centre(0.02f, -0.01f, 0.5f);
  const Camera cam = Camera::look_at(
      Intrinsics::from_fov(128, 128, 42.0),
      centre + Eigen::Vector3f(0.4f, 0.2f, 0.3f) * (0.5f / std::sqrt(0.29f)), centre);
  Instance inst;
  inst.mesh = sphere;
  inst.pose.translation() = centre;
  inst.pose.linear() = so3::from_axis_angle({1, 2, 3}, 0.7).toRotationMatrix().cast<float>();
  const RgbdBatch& b = r.render({cam}, {{inst}});
  PointCloud pts;
  back_project(b, 0, 0, cam, kObject, &pts);
  ASSERT_GT(pts.size(), 500u);
  double worst = 0;
  for (std::size_t i = 0; i < pts.size(); ++i)
    worst = std::max(worst, std::abs(double((pts.xyz(i) - centre).norm()) - kRadius));
  EXPECT_LT(worst, 1e-3) << "back-projected points off the sphere (m)";
  std::printf("sphere: %zu points, worst radial error %.2e m\n", pts.size(), worst);
  // Each pixel: object iff its ray hits the analytic sphere; a 1-pixel band at the silhouette
  // (where the tessellation and the analytic outline can disagree) is left out.
  int mismatches = 0, checked = 0;
  for (int v = 0; v < 128; ++v) {
    for (int u = 0; u < 128; ++u) {
      const Eigen::Vector3f d = pixel_ray(cam, u, v);
      const bool in = ray_sphere(cam.position(), d, centre, kRadius * 0.97f) > 0;
      const bool out = ray_sphere(cam.position(), d, centre, kRadius * 1.03f) < 0;
      if (!in && !out) continue;
      ++checked;
      const std::uint8_t s = b.segment(0, 0, u, v);
      if ((in && s != kObject) || (out && s != kBackground)) ++mismatches;
      if (in) {
        // metric depth = camera-frame z of the analytic hit point
        const float t = ray_sphere(cam.position(), d, centre, kRadius);
        const Eigen::Vector3f hit = cam.world_from_camera.inverse() * (cam.position() + t * d);
        EXPECT_NEAR(b.depth_m(0, 0, u, v), hit.z(), 1e-3f) << u << "," << v;
      }
      if (out) {
        EXPECT_EQ(b.depth_m(0, 0, u, v), 0.f);
      }
    }
  }
  EXPECT_GT(checked, 128 * 128 * 9 / 10);
  EXPECT_EQ(mismatches, 0);
}

TEST(RenderGeometry, PlanePointsLieOnThePlaneAndOccludeTheSphere) {
  REORIENT_RENDERER_OR_SKIP(r);
  static const int plate = r.add_mesh(mesh_build::box({0.3f, 0.3f, 0.002f}));
  static const int sphere =
      r.add_mesh(mesh_build::ellipsoid(Eigen::Vector3f::Constant(kRadius), 32, 64));
  // A tilted plate (the "hand") whose top face passes through p0 with normal n, and a sphere
  // half hidden behind it.
  const Eigen::Matrix3f R = so3::from_axis_angle({1, 1, 0}, 0.5).toRotationMatrix().cast<float>();
  const Eigen::Vector3f n = R.col(2);
  const Eigen::Vector3f p0(0, 0, 0.5f);
  Instance hand;
  hand.mesh = plate;
  hand.segment = kHand;
  hand.pose.linear() = R;
  hand.pose.translation() = p0 - 0.001f * n;  // the top face (z = +1 mm) through p0
  const Eigen::Vector3f eye = p0 + 0.5f * n;
  const Camera cam = Camera::look_at(Intrinsics::from_fov(128, 128, 42.0), eye, p0);
  Instance ball;
  ball.mesh = sphere;
  ball.pose.translation() = p0 + 0.08f * n + 0.1f * R.col(0);  // in front of the plate, off-centre
  const RgbdBatch& b = r.render({cam}, {{hand, ball}});
  PointCloud plane_pts, ball_pts;
  back_project(b, 0, 0, cam, kHand, &plane_pts);
  back_project(b, 0, 0, cam, kObject, &ball_pts);
  ASSERT_GT(plane_pts.size(), 5000u);
  ASSERT_GT(ball_pts.size(), 300u);
  double worst = 0;
  for (std::size_t i = 0; i < plane_pts.size(); ++i)
    worst = std::max(worst, std::abs(double(n.dot(plane_pts.xyz(i) - p0))));
  EXPECT_LT(worst, 1e-3) << "plate points off the plane (m)";
  std::printf("plane: %zu points, worst error %.2e m\n", plane_pts.size(), worst);
  for (std::size_t i = 0; i < ball_pts.size(); ++i)
    EXPECT_NEAR((ball_pts.xyz(i) - ball.pose.translation()).norm(), kRadius, 1e-3);
  // Pixels whose ray hits the ball first are object; rays that hit the plate inside its extent
  // and miss the ball are hand.
  int wrong = 0;
  for (int v = 0; v < 128; ++v) {
    for (int u = 0; u < 128; ++u) {
      const Eigen::Vector3f d = pixel_ray(cam, u, v);
      const std::uint8_t s = b.segment(0, 0, u, v);
      if (ray_sphere(eye, d, ball.pose.translation(), kRadius * 0.97f) > 0 && s != kObject) ++wrong;
      const float t = n.dot(p0 - eye) / n.dot(d);
      const Eigen::Vector3f local = R.transpose() * (eye + t * d - p0);
      const bool on_plate = std::abs(local.x()) < 0.145f && std::abs(local.y()) < 0.145f;
      if (on_plate && ray_sphere(eye, d, ball.pose.translation(), kRadius * 1.03f) < 0 &&
          s != kHand)
        ++wrong;
    }
  }
  EXPECT_EQ(wrong, 0);
}

}  // namespace
}  // namespace reorient::render
