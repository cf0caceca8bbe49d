// The closed-mesh primitives against closed-form areas and volumes.
#include "engine/assets/mesh_builders.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace reorient::mesh_build {
namespace {

constexpr double kPi = 3.14159265358979323846;

void expect_closed(const Mesh& m) {
  m.check();
  const EdgeReport r = edge_report(m, 0.f);  // shared vertices: no welding needed
  EXPECT_EQ(r.boundary, 0u);
  EXPECT_EQ(r.non_manifold, 0u);
}

double polygon_area(const Polygon& p) { return 0.5 * std::abs(signed_area2(p)); }

TEST(Revolve, CylinderMatchesItsPolygonalPrism) {
  const int n = 64;
  const Mesh m = cylinder(0.5f, -1.f, 2.f, n);
  expect_closed(m);
  const double base = 0.5 * n * std::sin(2 * kPi / n) * 0.25;  // regular n-gon, r = 0.5
  const double side = n * 2 * 0.5 * std::sin(kPi / n);         // its perimeter
  EXPECT_NEAR(volume(m), base * 3.0, 1e-5);
  EXPECT_NEAR(surface_area(m), 2 * base + side * 3.0, 1e-5);
  EXPECT_EQ(m.vertices.size(), 2u + 2u * n);
}

TEST(Revolve, EllipsoidAndCapsuleApproachTheirVolumes) {
  const Mesh e = ellipsoid({1.f, 2.f, 3.f}, 64, 128);
  expect_closed(e);
  EXPECT_NEAR(volume(e), 4.0 / 3.0 * kPi * 6.0, 0.005 * 4.0 / 3.0 * kPi * 6.0);
  const Mesh c = capsule(1.f, 0.f, 2.f, 16, 128);
  expect_closed(c);
  const double want = kPi * 2.0 + 4.0 / 3.0 * kPi;
  EXPECT_NEAR(volume(c), want, 0.005 * want);
  EXPECT_NEAR(bounding_box(c).sizes().z(), 4.f, 1e-6f);
}

TEST(Boxes, GridAndRoundedBoxes) {
  const Mesh g = grid_box({0.f, 1.f, 3.f}, {0.f, 2.f}, {-1.f, 0.f, 0.5f, 1.f});
  expect_closed(g);
  EXPECT_NEAR(volume(g), 3.0 * 2.0 * 2.0, 1e-5);
  EXPECT_NEAR(surface_area(g), 2 * (6.0 + 6.0 + 4.0), 1e-5);
  // Quads per pair of sides: 1 x 3 (+-x), 3 x 2 (+-y), 2 x 1 (+-z); two triangles each.
  EXPECT_EQ(g.faces.size(), 2u * (3 + 6 + 2) * 2);

  const double a = 2, b = 3, c = 4, r = 0.5;
  const Mesh m = rounded_box({2.f, 3.f, 4.f}, 0.5f, 8);
  expect_closed(m);
  const double ia = a - 2 * r, ib = b - 2 * r, ic = c - 2 * r;
  const double want = ia * ib * ic + 2 * r * (ia * ib + ib * ic + ia * ic) +
                      kPi * r * r * (ia + ib + ic) + 4.0 / 3.0 * kPi * r * r * r;
  EXPECT_NEAR(volume(m), want, 0.003 * want);
  EXPECT_NEAR(bounding_box(m).sizes().x(), 2.f, 1e-5f);
  EXPECT_NEAR(volume(box({1.f, 2.f, 3.f})), 6.0, 1e-6);
}

TEST(Triangulate, CoversAPolygonWithHolesExactly) {
  // A comb (many reflex corners) with two square holes in its back.
  Polygon comb{{0.f, 0.f}, {10.f, 0.f}, {10.f, 4.f}};
  for (int t = 4; t >= 0; --t) {
    const float x = 2.f * t;
    comb.insert(comb.end(), {{x + 1.5f, 4.f}, {x + 1.5f, 9.f}, {x + 0.5f, 9.f}, {x + 0.5f, 4.f}});
  }
  comb.emplace_back(0.f, 4.f);
  const Polygon h1{{1.f, 1.f}, {1.f, 3.f}, {3.f, 3.f}, {3.f, 1.f}};  // clockwise
  const Polygon h2 = ellipse({7.f, 2.f}, {1.5f, 1.f}, 20);           // counter-clockwise
  const std::vector<Eigen::Vector3i> tris = triangulate({comb, h1, h2});
  std::vector<Eigen::Vector2f> pts = comb;
  pts.insert(pts.end(), h1.begin(), h1.end());
  pts.insert(pts.end(), h2.begin(), h2.end());
  double area = 0.0;
  for (const Eigen::Vector3i& t : tris) {
    const double a2 = signed_area2({pts[t[0]], pts[t[1]], pts[t[2]]});
    EXPECT_GT(a2, 0.0) << "triangles are counter-clockwise and not degenerate";
    area += 0.5 * a2;
  }
  EXPECT_EQ(tris.size(), pts.size() + 2 * 2 - 2);  // n + 2h - 2 for a polygon with h holes
  EXPECT_NEAR(area, polygon_area(comb) - polygon_area(h1) - polygon_area(h2), 1e-4);
  EXPECT_NEAR(polygon_area(comb), 40.0 + 5 * 5.0, 1e-4);
}

TEST(Extrude, PrismWithHoleAndBossesIsClosedWithTheRightVolume) {
  const Polygon outer = {{0.f, 0.f}, {6.f, 0.f}, {6.f, 4.f}, {0.f, 4.f}};
  const Polygon hole = ellipse({1.5f, 2.f}, {0.8f, 0.8f}, 24);
  const Boss top{ellipse({4.5f, 2.f}, {1.f, 1.f}, 24), 0.7f, 0.f};
  const Boss both{{{2.8f, 0.5f}, {3.3f, 0.5f}, {3.3f, 3.5f}, {2.8f, 3.5f}}, 0.2f, 0.4f};
  const Mesh m = extrude(outer, {hole}, -0.5f, 1.5f, {top, both});
  expect_closed(m);
  const double want = (24.0 - polygon_area(hole)) * 2.0 + polygon_area(top.outline) * 0.7 +
                      polygon_area(both.outline) * 0.6;
  EXPECT_NEAR(volume(m), want, 1e-4);
  EXPECT_NEAR(bounding_box(m).min().z(), -0.9f, 1e-6f);
  EXPECT_NEAR(bounding_box(m).max().z(), 2.2f, 1e-6f);
  // Either orientation of the input outline gives the same solid.
  const Polygon reversed(outer.rbegin(), outer.rend());
  EXPECT_NEAR(volume(extrude(reversed, {hole}, -0.5f, 1.5f)), (24.0 - polygon_area(hole)) * 2.0,
              1e-4);
}

TEST(Colour, PlanarTextureFollowsThePaintedFunction) {
  Mesh m = box({2.f, 1.f, 1.f});
  const Eigen::AlignedBox2f region(Eigen::Vector2f(-1.f, -0.5f), Eigen::Vector2f(1.f, 0.5f));
  auto tex = paint_texture(
      64, 32, [](const Eigen::Vector2f& uv) { return Eigen::Vector3f(uv.x(), uv.y(), 0.25f); });
  planar_uvs(&m, region, Eigen::AlignedBox2f(Eigen::Vector2f(0, 0), Eigen::Vector2f(1, 1)), tex);
  Rng rng(1);
  const PointCloud cloud = sample_surface(m, 400, rng);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f p = cloud.xyz(i), c = cloud.rgb(i);
    // Bilinear lookup of a linear ramp is exact away from the wrapping border pixels.
    if (std::abs(p.x()) > 0.95f || std::abs(p.y()) > 0.45f) continue;
    EXPECT_NEAR(c.x(), (p.x() + 1.f) / 2.f, 0.01f);
    EXPECT_NEAR(c.y(), p.y() + 0.5f, 0.01f);
    EXPECT_NEAR(c.z(), 0.25f, 0.01f);
  }
}

TEST(Colour, PaintFacesSeesCentroidsAndOutwardNormals) {
  Mesh m = box({1.f, 1.f, 1.f});
  paint_faces(&m, [](const Eigen::Vector3f& c, const Eigen::Vector3f& n) {
    EXPECT_NEAR(c.dot(n), 0.5f, 1e-6f);  // the centroid lies on the face the normal leaves
    EXPECT_NEAR(n.norm(), 1.f, 1e-6f);
    return Eigen::Vector3f(n.cwiseAbs());
  });
  ASSERT_EQ(m.face_colors.size(), m.faces.size());
  for (const Eigen::Vector3f& c : m.face_colors) EXPECT_FLOAT_EQ(c.sum(), 1.f);
}

}  // namespace
}  // namespace reorient::mesh_build
