#include "engine/assets/objects.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "engine/core/rng.h"
#include "engine/geometry/mesh.h"

namespace reorient {
namespace {

struct Expected {
  Eigen::Vector3f extents_mm;
  double mass_kg;
};

// The nominal sizes of the brief / YCB and the masses of ../shared/ycb/README.md.
const std::map<std::string, Expected>& expected() {
  static const std::map<std::string, Expected> kExpected = {
      {"peach", {{59.f, 59.f, 57.f}, 0.033}},
      {"pear", {{66.f, 66.f, 104.f}, 0.049}},
      {"rubiks_cube", {{57.f, 57.f, 57.f}, 0.094}},
      {"tuna_can", {{85.6f, 85.6f, 33.5f}, 0.171}},
      {"medium_clamp", {{87.f, 77.f, 29.f}, 0.059}},
      {"scissors", {{96.f, 202.f, 16.f}, 0.082}},
      {"large_marker", {{21.f, 121.f, 19.4f}, 0.0158}},
  };
  return kExpected;
}

// Orientation checks beyond edge_report: every directed edge (after merging vertices at the
// same position) is used once and its reverse once, and every connected part (faces joined by
// edges) encloses a positive volume. Returns the parts' volumes; `consistent` is set false on
// a badly oriented edge.
std::vector<double> part_volumes(const Mesh& m, bool* consistent) {
  std::map<std::array<float, 3>, int> ids;
  std::vector<int> id(m.vertices.size());
  for (std::size_t v = 0; v < m.vertices.size(); ++v) {
    const Eigen::Vector3f& p = m.vertices[v];
    id[v] = ids.emplace(std::array<float, 3>{p.x(), p.y(), p.z()}, static_cast<int>(ids.size()))
                .first->second;
  }
  std::vector<int> parent(m.faces.size());
  for (std::size_t f = 0; f < parent.size(); ++f) parent[f] = static_cast<int>(f);
  auto root = [&](int f) {
    while (parent[f] != f) f = parent[f] = parent[parent[f]];
    return f;
  };
  std::map<std::pair<int, int>, std::vector<int>> directed;  // edge -> faces using it
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    for (int c = 0; c < 3; ++c)
      directed[{id[m.faces[f][c]], id[m.faces[f][(c + 1) % 3]]}].push_back(static_cast<int>(f));
  }
  *consistent = true;
  for (const auto& [edge, faces] : directed) {
    auto reverse = directed.find({edge.second, edge.first});
    if (faces.size() != 1 || reverse == directed.end() || reverse->second.size() != 1) {
      *consistent = false;
      continue;
    }
    parent[root(faces[0])] = root(reverse->second[0]);
  }
  std::map<int, double> volume_of;
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    const Eigen::Vector3d a = m.vertices[m.faces[f][0]].cast<double>();
    const Eigen::Vector3d b = m.vertices[m.faces[f][1]].cast<double>();
    const Eigen::Vector3d c = m.vertices[m.faces[f][2]].cast<double>();
    volume_of[root(static_cast<int>(f))] += a.dot(b.cross(c)) / 6.0;
  }
  std::vector<double> out;
  for (const auto& [_, v] : volume_of) out.push_back(v);
  return out;
}

TEST(ObjectNames, AreTheSevenObjects) {
  std::vector<std::string> names = object_names();
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"large_marker", "medium_clamp", "peach", "pear",
                                             "rubiks_cube", "scissors", "tuna_can"}));
}

TEST(MakeObject, UnknownNameListsTheValidOnes) {
  try {
    make_object("banana");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("banana"), std::string::npos) << what;
    for (const std::string& n : object_names()) EXPECT_NE(what.find(n), std::string::npos) << what;
  }
}

class EveryObject : public ::testing::TestWithParam<std::string> {
 protected:
  const ObjectModel& model() const { return library_object(GetParam()); }
  const Expected& want() const { return expected().at(GetParam()); }
};

TEST_P(EveryObject, IsClosedAndOutwardFacing) {
  const Mesh& mesh = model().mesh;
  ASSERT_NO_THROW(mesh.check());
  const EdgeReport r = edge_report(mesh, 1e-6f);
  EXPECT_GT(r.edges, 0u);
  EXPECT_EQ(r.boundary, 0u);
  EXPECT_EQ(r.non_manifold, 0u);
  // Outward faces give a positive volume, and no part is turned inside out: the volume is a
  // plausible fraction of the bounding box.
  const Eigen::Vector3f size = bounding_box(mesh).sizes();
  const double box = static_cast<double>(size.x()) * size.y() * size.z();
  EXPECT_GT(volume(mesh), 0.03 * box);
  EXPECT_LT(volume(mesh), box);
  bool consistent = false;
  const std::vector<double> parts = part_volumes(mesh, &consistent);
  EXPECT_TRUE(consistent) << "a directed edge is used twice or has no reverse";
  for (double v : parts) EXPECT_GT(v, 0.0) << "a part faces inwards";
}

TEST_P(EveryObject, HasTheNominalSizeCentredOnTheOrigin) {
  const Eigen::AlignedBox3f bbox = bounding_box(model().mesh);
  EXPECT_LT(bbox.center().norm(), 1e-6f);
  const Eigen::Vector3f nominal = want().extents_mm * 1e-3f;
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(model().extents[a], nominal[a], 1e-6f) << "axis " << a;
    EXPECT_NEAR(bbox.sizes()[a], nominal[a], 0.1f * nominal[a])
        << "axis " << a << ": mesh " << bbox.sizes()[a] * 1e3f << " mm, nominal "
        << nominal[a] * 1e3f << " mm";
  }
}

TEST_P(EveryObject, HasTheYcbMassAndAPlausibleDensity) {
  EXPECT_DOUBLE_EQ(model().mass_kg, want().mass_kg);
  EXPECT_EQ(model().name, GetParam());
  const double density = model().mass_kg / volume(model().mesh);  // kg / m^3
  EXPECT_GT(density, 150.0);
  EXPECT_LT(density, 5000.0);
}

TEST_P(EveryObject, ColourPatternIsNotUniform) {
  Rng rng(11);
  const PointCloud cloud = sample_surface(model().mesh, 6000, rng);
  // Colour bins of 4 levels per channel; at least three of them hold >= 2 % of the points.
  std::map<int, int> bins;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f c = cloud.rgb(i);
    int key = 0;
    for (int k = 0; k < 3; ++k) key = key * 4 + std::min(3, static_cast<int>(c[k] * 4.f));
    ++bins[key];
  }
  int populated = 0;
  for (const auto& [_, n] : bins) populated += n >= 0.02 * cloud.size() ? 1 : 0;
  EXPECT_GE(populated, 3);
}

TEST_P(EveryObject, SamplingIsDeterministicForASeed) {
  Rng a(5), b(5), c(6);
  const PointCloud pa = sample_surface(model().mesh, 500, a);
  const PointCloud pb = sample_surface(model().mesh, 500, b);
  const PointCloud pc = sample_surface(model().mesh, 500, c);
  EXPECT_EQ(pa.values(), pb.values());
  EXPECT_NE(pa.values(), pc.values());
}

TEST_P(EveryObject, MakeObjectIsDeterministic) {
  const ObjectModel again = make_object(GetParam());
  const Mesh& m = model().mesh;
  ASSERT_EQ(again.mesh.vertices.size(), m.vertices.size());
  ASSERT_EQ(again.mesh.faces.size(), m.faces.size());
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    ASSERT_EQ(again.mesh.vertices[i], m.vertices[i]) << "vertex " << i;
  EXPECT_EQ(again.mesh.faces, m.faces);
  EXPECT_EQ(again.mesh.face_colors, m.face_colors);
  EXPECT_EQ(again.mesh.vertex_colors, m.vertex_colors);
  EXPECT_EQ(again.mesh.uvs, m.uvs);
  if (m.texture) {
    EXPECT_EQ(again.mesh.texture->rgb, m.texture->rgb);
  }
}

INSTANTIATE_TEST_SUITE_P(Library, EveryObject, ::testing::ValuesIn(object_names()),
                         [](const auto& info) { return info.param; });

// The objects whose shape is (nearly) symmetric under rotations: the colour pattern must tell
// the +x half from the -x half.
class SymmetricObject : public ::testing::TestWithParam<std::string> {};

TEST_P(SymmetricObject, ColourMarksPlusXFromMinusX) {
  Rng rng(12);
  const PointCloud cloud = sample_surface(library_object(GetParam()).mesh, 8000, rng);
  Eigen::Vector3d sum[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  int count[2] = {0, 0};
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const int side = cloud.xyz(i).x() > 0.f ? 1 : 0;
    sum[side] += cloud.rgb(i).cast<double>();
    ++count[side];
  }
  ASSERT_GT(count[0], 1000);
  ASSERT_GT(count[1], 1000);
  const Eigen::Vector3d diff = sum[1] / count[1] - sum[0] / count[0];
  EXPECT_GT(diff.cwiseAbs().maxCoeff(), 0.04) << diff.transpose();
}

INSTANTIATE_TEST_SUITE_P(Library, SymmetricObject,
                         ::testing::Values("peach", "rubiks_cube", "tuna_can", "large_marker"),
                         [](const auto& info) { return info.param; });

TEST(LibraryObject, IsOneSharedInstanceAcrossThreads) {
  std::vector<const ObjectModel*> seen(4, nullptr);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&seen, t] { seen[t] = &library_object("pear"); });
  for (std::thread& t : threads) t.join();
  for (const ObjectModel* p : seen) EXPECT_EQ(p, seen[0]);
  EXPECT_EQ(&library_object("pear"), seen[0]);
  EXPECT_THROW(library_object("nope"), std::invalid_argument);
}

// 54 stickers, 9 per face, in the standard scheme: opposite faces white/yellow, red/orange,
// blue/green, all as per-face colours of one closed mesh.
TEST(RubiksCube, HasNineStickersPerFaceInTheStandardScheme) {
  const Mesh& m = library_object("rubiks_cube").mesh;
  ASSERT_EQ(m.face_colors.size(), m.faces.size());
  ASSERT_FALSE(m.texture);
  ASSERT_TRUE(m.vertex_colors.empty());
  std::map<std::array<float, 3>, double> area;  // colour -> area (m^2)
  std::map<std::array<float, 3>, Eigen::Vector3d> normal;
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    const Eigen::Vector3f a = m.vertices[m.faces[f][0]], b = m.vertices[m.faces[f][1]],
                          c = m.vertices[m.faces[f][2]];
    const Eigen::Vector3f n = (b - a).cross(c - a);
    const std::array<float, 3> key{m.face_colors[f][0], m.face_colors[f][1], m.face_colors[f][2]};
    area[key] += 0.5 * n.norm();
    if (normal.find(key) == normal.end()) normal[key] = Eigen::Vector3d::Zero();
    normal[key] += 0.5 * n.cast<double>();
  }
  ASSERT_EQ(area.size(), 7u) << "six sticker colours and the black body";
  const double sticker = 0.0166 * 0.0166;
  std::map<std::string, Eigen::Vector3d> side;  // sticker colour -> outward direction
  for (const auto& [key, a] : area) {
    const Eigen::Vector3d dir = normal[key].normalized();
    if (dir.cwiseAbs().maxCoeff() < 0.999) continue;  // the black body faces every way
    EXPECT_NEAR(a, 9 * sticker, 0.01 * 9 * sticker);
    const float r = key[0], g = key[1], b = key[2];
    std::string name = r > 0.9f && g > 0.9f && b > 0.9f                ? "white"
                       : r > 0.9f && g > 0.75f && b < 0.1f             ? "yellow"
                       : r > 0.9f && g > 0.25f && g < 0.5f && b < 0.1f ? "orange"
                       : r > 0.6f && g < 0.15f                         ? "red"
                       : g > 0.5f && r < 0.1f && b < 0.4f              ? "green"
                       : b > 0.6f && r < 0.1f                          ? "blue"
                                                                       : "?";
    side[name] = dir;
  }
  ASSERT_EQ(side.size(), 6u);
  EXPECT_EQ(side.count("?"), 0u);
  for (const auto& [p, q] : std::vector<std::pair<std::string, std::string>>{
           {"white", "yellow"}, {"red", "orange"}, {"blue", "green"}}) {
    EXPECT_NEAR(side[p].dot(side[q]), -1.0, 1e-6) << p << " opposite " << q;
  }
  EXPECT_NEAR(side["white"].z(), 1.0, 1e-6);
  EXPECT_NEAR(side["green"].y(), -1.0, 1e-6);
  EXPECT_NEAR(side["red"].x(), 1.0, 1e-6);  // white up, green front: red on the right
}

}  // namespace
}  // namespace reorient
