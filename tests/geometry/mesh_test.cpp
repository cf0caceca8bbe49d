#include "engine/geometry/mesh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>

namespace reorient {
namespace {

// The unit cube [0,1]^3 shifted by `o`, 8 shared vertices, 12 outward (CCW) triangles.
Mesh cube(const Eigen::Vector3f& o = Eigen::Vector3f::Zero()) {
  Mesh m;
  for (int i = 0; i < 8; ++i) {
    m.vertices.push_back(o + Eigen::Vector3f(i & 1, (i >> 1) & 1, i >> 2));
  }
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.faces.emplace_back(q[0], q[1], q[2]);
    m.faces.emplace_back(q[0], q[2], q[3]);
  }
  return m;
}

// Two disjoint triangles in z = 0: area 0.5 (x in [0, 1]) and 1.5 (x in [2, 5]).
Mesh two_triangles() {
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}, {5, 0, 0}, {2, 1, 0}};
  m.faces = {{0, 1, 2}, {3, 4, 5}};
  return m;
}

// 2x2 texture, row 0 at the top: red green / blue white.
std::shared_ptr<Texture> checker() {
  auto t = std::make_shared<Texture>();
  t->width = 2;
  t->height = 2;
  t->rgb = {255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255};
  return t;
}

void expect_color(const Eigen::Vector3f& got, const Eigen::Vector3f& want, float tol = 1e-6f) {
  EXPECT_LT((got - want).cwiseAbs().maxCoeff(), tol) << got.transpose() << " vs "
                                                     << want.transpose();
}

TEST(Mesh, CubeAreaVolumeCentroidBox) {
  const Mesh m = cube({1, 2, 3});
  EXPECT_NEAR(surface_area(m), 6.0, 1e-9);
  EXPECT_NEAR(volume(m), 1.0, 1e-9);
  EXPECT_LT((solid_centroid(m) - Eigen::Vector3d(1.5, 2.5, 3.5)).norm(), 1e-9);
  const Eigen::AlignedBox3f box = bounding_box(m);
  EXPECT_EQ(box.min(), Eigen::Vector3f(1, 2, 3));
  EXPECT_EQ(box.max(), Eigen::Vector3f(2, 3, 4));
  Mesh inverted = m;
  for (auto& f : inverted.faces) std::swap(f[1], f[2]);
  EXPECT_NEAR(volume(inverted), -1.0, 1e-9);
  EXPECT_THROW(solid_centroid(two_triangles()), std::invalid_argument);
}

TEST(Mesh, SolidCentroidOfAnAsymmetricSolid) {
  // A box 2 x 1 x 1 stretched from the unit cube: centroid at (1, 0.5, 0.5), volume 2.
  Mesh m = cube();
  transform(&m, Eigen::Vector3f(2, 1, 1).asDiagonal(), Eigen::Vector3f::Zero());
  EXPECT_NEAR(volume(m), 2.0, 1e-9);
  EXPECT_LT((solid_centroid(m) - Eigen::Vector3d(1, 0.5, 0.5)).norm(), 1e-9);
  // Rotated and moved: the centroid moves with it.
  const Eigen::Matrix3f r =
      Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1, 2, 3).normalized()).toRotationMatrix();
  transform(&m, r, Eigen::Vector3f(0.5f, -1.f, 2.f));
  const Eigen::Vector3d want = (r * Eigen::Vector3f(1, 0.5f, 0.5f)).cast<double>() +
                               Eigen::Vector3d(0.5, -1, 2);
  EXPECT_LT((solid_centroid(m) - want).norm(), 1e-5);
  EXPECT_NEAR(volume(m), 2.0, 1e-5);
}

TEST(Mesh, EdgeReportClosedOpenAndNonManifold) {
  const EdgeReport closed = edge_report(cube());
  EXPECT_EQ(closed.edges, 18u);
  EXPECT_EQ(closed.boundary, 0u);
  EXPECT_EQ(closed.non_manifold, 0u);

  // The same cube with every face's corners duplicated (as an OBJ with per-face vertices).
  Mesh soup;
  const Mesh c = cube();
  for (const auto& f : c.faces) {
    const int base = static_cast<int>(soup.vertices.size());
    for (int k = 0; k < 3; ++k) {
      soup.vertices.push_back(c.vertices[f[k]]);
    }
    soup.faces.emplace_back(base, base + 1, base + 2);
  }
  EXPECT_EQ(edge_report(soup, 0.f).boundary, 0u);  // identical positions always weld
  EXPECT_EQ(edge_report(soup, 0.f).edges, 18u);
  // Move each copy by up to 2e-4: a 1e-3 tolerance welds them, 1e-6 does not.
  for (std::size_t i = 0; i < soup.vertices.size(); ++i) {
    soup.vertices[i] += Eigen::Vector3f::Constant(1e-4f * static_cast<float>(i % 3)) / 1.8f;
  }
  EXPECT_EQ(edge_report(soup, 1e-3f).boundary, 0u);
  EXPECT_EQ(edge_report(soup, 1e-3f).edges, 18u);
  EXPECT_EQ(edge_report(soup, 1e-6f).boundary, 36u);  // every edge of every face is unique

  Mesh open = cube();
  open.faces.erase(open.faces.begin() + 2, open.faces.begin() + 4);  // remove the top quad
  const EdgeReport r = edge_report(open);
  EXPECT_EQ(r.boundary, 4u);
  EXPECT_EQ(r.edges, 17u);

  Mesh fan;  // three triangles on one edge
  fan.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  fan.faces = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  EXPECT_EQ(edge_report(fan).non_manifold, 1u);
}

TEST(Mesh, CheckNamesTheProblem) {
  Mesh m = cube();
  EXPECT_NO_THROW(m.check());
  m.faces[3][1] = 8;
  try {
    m.check();
    FAIL() << "expected a throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("face 3 uses vertex 8"), std::string::npos) << e.what();
  }
  m = cube();
  m.face_colors.resize(5);
  EXPECT_THROW(m.check(), std::invalid_argument);
  m = cube();
  m.texture = checker();
  EXPECT_THROW(m.check(), std::invalid_argument);  // a texture without uvs
}

TEST(Mesh, SamplingIsProportionalToArea) {
  const Mesh m = two_triangles();
  Rng rng(1);
  const int n = 20000;
  const PointCloud c = sample_surface(m, n, rng);
  ASSERT_EQ(c.size(), static_cast<std::size_t>(n));
  int small = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3f p = c.xyz(i);
    EXPECT_EQ(p.z(), 0.f);
    if (p.x() <= 1.f) {
      ++small;
      EXPECT_LE(p.x() + p.y(), 1.f + 1e-6f);
    } else {
      EXPECT_GE(p.x(), 2.f - 1e-6f);
      EXPECT_LE((p.x() - 2.f) / 3.f + p.y(), 1.f + 1e-6f);
    }
    EXPECT_GE(p.y(), -1e-6f);
  }
  // Chi-square with one degree of freedom against 1:3, below the 1% critical value 6.635.
  const double e_small = n * 0.25;
  const double e_large = n * 0.75;
  const double chi2 = std::pow(small - e_small, 2) / e_small +
                      std::pow((n - small) - e_large, 2) / e_large;
  EXPECT_LT(chi2, 6.635) << small;
}

TEST(Mesh, SamplingIsUniformInsideATriangle) {
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.faces = {{0, 1, 2}};
  Rng rng(2);
  const PointCloud c = sample_surface(m, 20000, rng);
  // Uniform density: the centroid is (1/3, 1/3) and a quarter of the points have x + y < 1/2.
  EXPECT_LT((centroid(c) - Eigen::Vector3f(1.f / 3, 1.f / 3, 0)).norm(), 0.01f);
  int inner = 0;
  for (std::size_t i = 0; i < c.size(); ++i) inner += c.xyz(i).x() + c.xyz(i).y() < 0.5f;
  EXPECT_NEAR(inner / 20000.0, 0.25, 0.01);
}

TEST(Mesh, SamplesLieOnTheCubeSurface) {
  Rng rng(3);
  const Mesh m = cube({-0.5f, -0.5f, -0.5f});
  const PointCloud c = sample_surface(m, 5000, rng);
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_NEAR(c.xyz(i).cwiseAbs().maxCoeff(), 0.5f, 1e-6f);
    expect_color(c.rgb(i), m.default_color);
  }
  Mesh flat;
  flat.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.faces = {{0, 1, 2}};
  EXPECT_THROW(sample_surface(flat, 10, rng), std::invalid_argument);
}

TEST(Mesh, ColoursFromFaceAndVertexSources) {
  Mesh m = two_triangles();
  m.face_colors = {{1, 0, 0}, {0, 0, 1}};
  Rng rng(4);
  PointCloud c = sample_surface(m, 200, rng);
  for (std::size_t i = 0; i < c.size(); ++i) {
    expect_color(c.rgb(i), c.xyz(i).x() <= 1.f ? Eigen::Vector3f(1, 0, 0)
                                                : Eigen::Vector3f(0, 0, 1));
  }
  // Vertex colours outrank face colours and interpolate: at (x, y) on the first triangle the
  // colour is (1 - x - y, x, y).
  m.vertex_colors = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}, {1, 1, 1}, {1, 1, 1}};
  c = sample_surface(m, 500, rng);
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3f p = c.xyz(i);
    if (p.x() <= 1.f) {
      expect_color(c.rgb(i), {1 - p.x() - p.y(), p.x(), p.y()}, 1e-5f);
    } else {
      expect_color(c.rgb(i), {1, 1, 1});
    }
  }
  expect_color(color_at(m, 0, 0.25f, 0.5f), {0.25f, 0.25f, 0.5f});
  EXPECT_THROW(color_at(m, 2, 0.f, 0.f), std::invalid_argument);
}

TEST(Mesh, TextureBilinearLookup) {
  const auto t = checker();
  expect_color(t->sample(0.25f, 0.75f), {1, 0, 0});  // top-left texel (v = 1 is the top)
  expect_color(t->sample(0.75f, 0.75f), {0, 1, 0});
  expect_color(t->sample(0.25f, 0.25f), {0, 0, 1});
  expect_color(t->sample(0.75f, 0.25f), {1, 1, 1});
  expect_color(t->sample(0.5f, 0.5f), {0.5f, 0.5f, 0.5f});        // all four
  expect_color(t->sample(0.5f, 0.75f), {0.5f, 0.5f, 0});          // red and green
  expect_color(t->sample(1.25f, -0.25f), {1, 0, 0});              // repeat
  expect_color(t->sample(0.f, 0.75f), {0.5f, 0.5f, 0});           // wraps to the right edge
  Texture empty;
  EXPECT_THROW(empty.sample(0.f, 0.f), std::invalid_argument);
}

TEST(Mesh, TextureOutranksOtherSources) {
  Mesh m = two_triangles();
  m.texture = checker();
  m.uvs = {{0.25f, 0.75f}, {0.75f, 0.25f}};
  m.face_uvs = {{0, 0, 0}, {1, 1, 1}};  // face 0 all red, face 1 all white
  m.vertex_colors.assign(6, Eigen::Vector3f(0, 1, 0));
  Rng rng(5);
  const PointCloud c = sample_surface(m, 300, rng);
  for (std::size_t i = 0; i < c.size(); ++i) {
    expect_color(c.rgb(i), c.xyz(i).x() <= 1.f ? Eigen::Vector3f(1, 0, 0)
                                                : Eigen::Vector3f(1, 1, 1));
  }
  // Interpolated uv: halfway between red's and green's texel centres.
  m.uvs = {{0.25f, 0.75f}, {0.75f, 0.75f}};
  m.face_uvs = {{0, 1, 0}, {1, 1, 1}};
  expect_color(color_at(m, 0, 0.5f, 0.f), {0.5f, 0.5f, 0});
  // An untextured face (-1 uvs) falls through to the vertex colours.
  m.face_uvs[1] = Eigen::Vector3i::Constant(-1);
  expect_color(color_at(m, 1, 0.3f, 0.3f), {0, 1, 0});
}

TEST(Mesh, PerVertexColoursAverageTheFaces) {
  Mesh m = two_triangles();
  m.vertices.push_back({9, 9, 9});  // unused
  m.faces.push_back({0, 1, 3});
  m.face_colors = {{1, 0, 0}, {0, 0, 1}, {0, 1, 0}};
  const auto v = per_vertex_colors(m);
  ASSERT_EQ(v.size(), 7u);
  expect_color(v[0], {0.5f, 0.5f, 0});  // faces 0 and 2
  expect_color(v[2], {1, 0, 0});
  expect_color(v[3], {0, 0.5f, 0.5f});  // faces 1 and 2
  expect_color(v[6], m.default_color);
}

TEST(Mesh, AppendKeepsChannelsConsistent) {
  Mesh a = two_triangles();
  a.face_colors = {{1, 0, 0}, {0, 0, 1}};
  Mesh b = cube({10, 0, 0});
  b.vertex_colors.assign(8, Eigen::Vector3f(0, 1, 0));
  append(&a, b);
  ASSERT_NO_THROW(a.check());
  EXPECT_EQ(a.vertices.size(), 14u);
  EXPECT_EQ(a.faces.size(), 14u);
  EXPECT_EQ(a.vertex_colors.size(), 14u);
  EXPECT_EQ(a.faces[2], Eigen::Vector3i(6, 8, 9));
  expect_color(color_at(a, 0, 0.2f, 0.2f), {1, 0, 0});  // from a's face colours
  expect_color(color_at(a, 5, 0.2f, 0.2f), {0, 1, 0});
  EXPECT_NEAR(surface_area(a), 8.0, 1e-6);

  // Textured + untextured: the untextured faces keep their face colours.
  Mesh t = two_triangles();
  t.texture = checker();
  t.uvs = {{0.75f, 0.25f}};
  t.face_uvs = {{0, 0, 0}, {0, 0, 0}};
  Mesh plain = cube();
  plain.face_colors.assign(12, Eigen::Vector3f(0, 0, 1));
  append(&plain, t);
  ASSERT_NO_THROW(plain.check());
  expect_color(color_at(plain, 0, 0.1f, 0.1f), {0, 0, 1});
  expect_color(color_at(plain, 12, 0.1f, 0.1f), {1, 1, 1});
  Mesh other = t;
  other.texture = checker();
  EXPECT_THROW(append(&plain, other), std::invalid_argument);

  // Differing default colours survive as face colours.
  Mesh g1 = cube(), g2 = cube({3, 0, 0});
  g2.default_color = {0.1f, 0.2f, 0.3f};
  append(&g1, g2);
  expect_color(color_at(g1, 0, 0.f, 0.f), {0.6f, 0.6f, 0.6f});
  expect_color(color_at(g1, 20, 0.f, 0.f), {0.1f, 0.2f, 0.3f});
  Mesh empty;
  append(&empty, g2);
  EXPECT_EQ(empty.vertices, g2.vertices);
}

TEST(Mesh, SamplingIsDeterministic) {
  Mesh m = cube();
  m.face_colors.assign(12, Eigen::Vector3f(0.2f, 0.4f, 0.8f));
  Rng a(6), b(6);
  EXPECT_EQ(sample_surface(m, 300, a).values(), sample_surface(m, 300, b).values());
  EXPECT_NE(sample_surface(m, 300, a).values(), sample_surface(m, 300, a).values());
}

}  // namespace
}  // namespace reorient
