#include "engine/geometry/mesh_simplify.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <tuple>
#include "tests/expect_error.h"
#include "tests/textured.h"

namespace reorient {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A closed UV sphere: poles, `rings` - 1 latitude rings of `segments` vertices.
Mesh sphere(float radius, int rings, int segments) {
  Mesh m;
  m.vertices.emplace_back(0.f, 0.f, -radius);
  for (int i = 1; i < rings; ++i) {
    const double t = kPi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double p = 2 * kPi * j / segments;
      m.vertices.emplace_back(float(radius * std::sin(t) * std::cos(p)),
                              float(radius * std::sin(t) * std::sin(p)),
                              float(-radius * std::cos(t)));
    }
  }
  m.vertices.emplace_back(0.f, 0.f, radius);
  const int top = static_cast<int>(m.vertices.size()) - 1;
  auto at = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  for (int j = 0; j < segments; ++j) m.faces.emplace_back(0, at(1, j + 1), at(1, j));
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      m.faces.emplace_back(at(i, j), at(i, j + 1), at(i + 1, j + 1));
      m.faces.emplace_back(at(i, j), at(i + 1, j + 1), at(i + 1, j));
    }
  for (int j = 0; j < segments; ++j)
    m.faces.emplace_back(at(rings - 1, j), at(rings - 1, j + 1), top);
  return m;
}

// A flat n x n grid of unit-size cells in z = 0; the left half red, the right half blue.
Mesh grid(int n, float cell) {
  Mesh m;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) m.vertices.emplace_back(j * cell, i * cell, 0.f);
  auto at = [&](int i, int j) { return i * (n + 1) + j; };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const Eigen::Vector3f c = j < n / 2 ? Eigen::Vector3f(1, 0, 0) : Eigen::Vector3f(0, 0, 1);
      m.faces.emplace_back(at(i, j), at(i, j + 1), at(i + 1, j + 1));
      m.faces.emplace_back(at(i, j), at(i + 1, j + 1), at(i + 1, j));
      m.face_colors.push_back(c);
      m.face_colors.push_back(c);
    }
  return m;
}

double face_area(const Mesh& m, std::size_t f) {
  const auto& t = m.faces[f];
  return 0.5 * (m.vertices[t[1]] - m.vertices[t[0]])
                   .cast<double>()
                   .cross((m.vertices[t[2]] - m.vertices[t[0]]).cast<double>())
                   .norm();
}

TEST(Simplify, SphereStaysWithinTheBoundAndClosed) {
  const float r = 0.03f;
  const Mesh fine = sphere(r, 64, 128);
  SimplifyReport report;
  SimplifyOptions options;
  options.max_error = 5e-4;
  const Mesh coarse = simplify(fine, options, &report);
  EXPECT_EQ(report.faces_before, fine.faces.size());
  EXPECT_EQ(report.faces_after, coarse.faces.size());
  EXPECT_LT(coarse.faces.size() * 5, fine.faces.size()) << coarse.faces.size() << " faces left";
  EXPECT_NO_THROW(coarse.check());
  const EdgeReport edges = edge_report(coarse);
  EXPECT_EQ(edges.boundary, 0u);
  EXPECT_EQ(edges.non_manifold, 0u);
  // Every kept vertex is an input vertex; every surface point is within the bound of the
  // sphere (the chord error of the larger faces), and the faces still face outwards.
  for (const auto& v : coarse.vertices) EXPECT_NEAR(v.norm(), r, 1e-6);
  Rng rng(4);
  const PointCloud samples = sample_surface(coarse, 4000, rng);
  double worst = 0;
  for (std::size_t i = 0; i < samples.size(); ++i)
    worst = std::max(worst, std::abs(double(samples.xyz(i).norm()) - r));
  EXPECT_LE(worst, 5e-4);
  EXPECT_GT(volume(coarse), 0.95 * 4.0 / 3.0 * kPi * r * r * r);
  // A bound ten times tighter keeps more of the mesh.
  options.max_error = 5e-5;
  EXPECT_GT(simplify(fine, options).faces.size(), 2 * coarse.faces.size());
}

TEST(Simplify, FlatRegionsCollapseButBoundariesAndColourEdgesStay) {
  const Mesh fine = grid(16, 0.01f);
  const Mesh coarse = simplify(fine, SimplifyOptions{});
  EXPECT_LT(coarse.faces.size(), fine.faces.size() / 4);
  ASSERT_EQ(coarse.face_colors.size(), coarse.faces.size());
  // Each colour keeps its area exactly: the outline and the red/blue border are locked.
  double red = 0, blue = 0;
  for (std::size_t f = 0; f < coarse.faces.size(); ++f) {
    (coarse.face_colors[f].x() > 0.5f ? red : blue) += face_area(coarse, f);
    const auto& t = coarse.faces[f];
    const Eigen::Vector3f& a = coarse.vertices[t[0]];
    const Eigen::Vector3f n = (coarse.vertices[t[1]] - a).cross(coarse.vertices[t[2]] - a);
    EXPECT_GT(n.z(), 0) << "face " << f << " flipped or degenerate";
  }
  EXPECT_NEAR(red, 0.08 * 0.16, 1e-9);
  EXPECT_NEAR(blue, 0.08 * 0.16, 1e-9);
  // Boundary vertices (the 64 on the outline) are all kept.
  int outline = 0;
  for (const auto& v : coarse.vertices)
    if (v.x() < 1e-6f || v.y() < 1e-6f || v.x() > 0.16f - 1e-6f || v.y() > 0.16f - 1e-6f) ++outline;
  EXPECT_EQ(outline, 64);
}

TEST(Simplify, VertexColoursAreKeptAndNotMergedAcrossASharpStep) {
  Mesh fine = sphere(0.03f, 32, 64);
  for (const auto& v : fine.vertices)
    fine.vertex_colors.push_back(v.z() > 0 ? Eigen::Vector3f(1, 0, 0) : Eigen::Vector3f(0, 0, 1));
  const Mesh coarse = simplify(fine, SimplifyOptions{});
  ASSERT_EQ(coarse.vertex_colors.size(), coarse.vertices.size());
  EXPECT_LT(coarse.faces.size(), fine.faces.size() / 2);
  std::set<std::tuple<float, float, float>> kept;
  for (std::size_t i = 0; i < fine.vertices.size(); ++i) {
    const auto& v = fine.vertices[i];
    const auto& c = fine.vertex_colors[i];
    kept.insert({v.x() + 10 * c.x(), v.y() + 10 * c.y(), v.z() + 10 * c.z()});
  }
  for (std::size_t i = 0; i < coarse.vertices.size(); ++i) {
    const auto& v = coarse.vertices[i];
    const auto& c = coarse.vertex_colors[i];
    EXPECT_TRUE(kept.count({v.x() + 10 * c.x(), v.y() + 10 * c.y(), v.z() + 10 * c.z()}))
        << "vertex " << i << " is not an input vertex with its own colour";
  }
  // The colour step is kept where it was: faces mixing red and blue corners lie along z = 0.
  for (const auto& t : coarse.faces) {
    bool red = false, blue = false;
    float zmax = 0;
    for (int c = 0; c < 3; ++c) {
      (coarse.vertex_colors[t[c]].x() > 0.5f ? red : blue) = true;
      zmax = std::max(zmax, std::abs(coarse.vertices[t[c]].z()));
    }
    if (red && blue) {
      EXPECT_LT(zmax, 0.004f);
    }
  }
}

TEST(Simplify, TexturedMeshesAreReturnedUnchanged) {
  Mesh m = grid(4, 0.01f);
  m.face_colors.clear();
  m = reorient::testing::with_flat_texture(m, 10, 20, 30);
  SimplifyReport report;
  const Mesh out = simplify(m, SimplifyOptions{}, &report);
  EXPECT_TRUE(report.textured);
  EXPECT_EQ(out.faces, m.faces);
  EXPECT_EQ(out.texture, m.texture);
}

TEST(Simplify, BadOptionsAndMeshesAreNamed) {
  const Mesh m = grid(2, 0.01f);
  SimplifyOptions o;
  o.max_error = 0;
  reorient::testing::expect_error([&] { simplify(m, o); }, "max_error");
  o = SimplifyOptions{};
  o.min_normal_cos = 1;
  reorient::testing::expect_error([&] { simplify(m, o); }, "min_normal_cos");
  o = SimplifyOptions{};
  o.max_color_step = -1;
  reorient::testing::expect_error([&] { simplify(m, o); }, "max_color_step");
  Mesh bad = m;
  bad.faces[0][1] = 99;
  EXPECT_THROW(simplify(bad, SimplifyOptions{}), std::invalid_argument);
}

}  // namespace
}  // namespace reorient
