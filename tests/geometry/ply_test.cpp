#include "engine/geometry/ply.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace reorient {
namespace {

namespace fs = std::filesystem;

class PlyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("reorient_ply_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path file(const std::string& name, const std::string& bytes) const {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
  fs::path path(const std::string& name) const { return dir_ / name; }

  fs::path dir_;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Raw little/big-endian encoders for hand-made files.
template <typename T>
void put(std::string* out, T v, bool big = false) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));  // the test host is little-endian (x86-64 / aarch64)
  if (big) std::reverse(b, b + sizeof(T));
  out->append(reinterpret_cast<const char*>(b), sizeof(T));
}

PointCloud random_cloud(std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.push_back({float(rng.normal()), float(rng.normal() * 1e-3), float(rng.normal() * 1e3)},
                {float(rng.uniform()), float(rng.uniform()), float(rng.uniform())});
  }
  return c;
}

void expect_same_cloud(const PointCloud& got, const PointCloud& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got.xyz(i), want.xyz(i)) << i;
    EXPECT_LE((got.rgb(i) - want.rgb(i)).cwiseAbs().maxCoeff(), 0.5f / 255 + 1e-6f) << i;
  }
}

// Expect read_ply(p) to throw a PlyError whose message names the file and contains `what`.
void expect_ply_error(const fs::path& p, const std::string& what) {
  try {
    read_ply(p);
    ADD_FAILURE() << "no PlyError for " << p;
  } catch (const PlyError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
  }
}

TEST_F(PlyTest, BinaryRoundTrip) {
  const PointCloud c = random_cloud(300, 1);
  const fs::path p = path("cloud.ply");
  write_ply(p, c);
  EXPECT_FALSE(fs::exists(p.string() + ".tmp"));
  const std::string bytes = slurp(p);
  EXPECT_EQ(bytes.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  const std::size_t header = bytes.find("end_header\n") + 11;
  EXPECT_EQ(bytes.size() - header, 300u * 15);
  expect_same_cloud(read_ply(p), c);
}

TEST_F(PlyTest, AsciiRoundTrip) {
  PointCloud c = random_cloud(200, 2);
  c.rgb(0) = Eigen::Vector3f(0.f, 1.f, 128.f / 255.f);
  const fs::path p = path("cloud_ascii.ply");
  write_ply(p, c, PlyFormat::kAscii);
  EXPECT_EQ(slurp(p).rfind("ply\nformat ascii 1.0\n", 0), 0u);
  const PointCloud r = read_ply(p);
  expect_same_cloud(r, c);
  EXPECT_EQ(r.rgb(0), Eigen::Vector3f(0.f, 1.f, 128.f / 255.f));
  // Overwriting replaces the file whole.
  write_ply(p, random_cloud(3, 3), PlyFormat::kAscii);
  EXPECT_EQ(read_ply(p).size(), 3u);
}

TEST_F(PlyTest, EmptyCloudRoundTrip) {
  const fs::path p = path("empty.ply");
  write_ply(p, PointCloud());
  EXPECT_EQ(read_ply(p).size(), 0u);
}

TEST_F(PlyTest, SkipsExtraPropertiesAndFaceListsInBinary) {
  // A face element with lists *before* the vertices: the lists must be parsed to find them.
  std::string b =
      "ply\nformat binary_little_endian 1.0\ncomment made by hand\nobj_info test\n"
      "element face 2\nproperty list uchar int vertex_indices\nproperty uchar flag\n"
      "element vertex 3\nproperty float x\nproperty float nx\nproperty float y\n"
      "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
      "property uchar alpha\nproperty list ushort float extra\n"
      "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n";
  put<std::uint8_t>(&b, 3);
  for (int i : {0, 1, 2}) put<std::int32_t>(&b, i);
  put<std::uint8_t>(&b, 7);
  put<std::uint8_t>(&b, 4);
  for (int i : {0, 1, 2, 0}) put<std::int32_t>(&b, i);
  put<std::uint8_t>(&b, 9);
  for (int v = 0; v < 3; ++v) {
    put<float>(&b, 1.f + v);
    put<float>(&b, 99.f);  // nx
    put<float>(&b, 2.f + v);
    put<float>(&b, 3.f + v);
    put<std::uint8_t>(&b, 255);
    put<std::uint8_t>(&b, static_cast<std::uint8_t>(100 * v));
    put<std::uint8_t>(&b, 0);
    put<std::uint8_t>(&b, 17);  // alpha
    put<std::uint16_t>(&b, static_cast<std::uint16_t>(v));
    for (int k = 0; k < v; ++k) put<float>(&b, -1.f);
  }
  put<std::int32_t>(&b, 0);
  put<std::int32_t>(&b, 1);
  const PointCloud c = read_ply(file("extra.ply", b));
  ASSERT_EQ(c.size(), 3u);
  for (int v = 0; v < 3; ++v) {
    EXPECT_EQ(c.xyz(v), Eigen::Vector3f(1.f + v, 2.f + v, 3.f + v));
    EXPECT_EQ(c.rgb(v), Eigen::Vector3f(1.f, 100.f * v / 255.f, 0.f));
  }
}

TEST_F(PlyTest, AsciiWithFacesAndNoColour) {
  const std::string a =
      "ply\r\nformat ascii 1.0\r\nelement vertex 2\r\nproperty double x\r\nproperty int y\r\n"
      "property short z\r\nproperty float quality\r\nelement face 1\r\n"
      "property list uchar uint vertex_indices\r\nend_header\r\n"
      "0.5 -2 7 0.25\r\n1e-3 4 -8 1\r\n3 0 1 1\r\n";
  const PointCloud c = read_ply(file("ascii.ply", a));
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.xyz(0), Eigen::Vector3f(0.5f, -2.f, 7.f));
  EXPECT_EQ(c.xyz(1), Eigen::Vector3f(1e-3f, 4.f, -8.f));
  EXPECT_EQ(c.rgb(1), Eigen::Vector3f::Constant(0.6f));
}

TEST_F(PlyTest, BigEndianWithDoublesAndFloatColours) {
  std::string b =
      "ply\nformat binary_big_endian 1.0\nelement vertex 2\nproperty float64 x\n"
      "property float64 y\nproperty float64 z\nproperty int16 pad\nproperty float32 red\n"
      "property float32 green\nproperty float32 blue\nend_header\n";
  const double xyz[2][3] = {{0.1, -2.5, 1e6}, {123.456789, 0.0, -7.0}};
  for (int v = 0; v < 2; ++v) {
    for (double d : xyz[v]) put<double>(&b, d, true);
    put<std::int16_t>(&b, -3, true);
    put<float>(&b, 0.25f, true);
    put<float>(&b, 1.5f, true);  // clamped to 1
    put<float>(&b, 0.75f, true);
  }
  const PointCloud c = read_ply(file("big.ply", b));
  ASSERT_EQ(c.size(), 2u);
  for (int v = 0; v < 2; ++v) {
    EXPECT_EQ(c.xyz(v), Eigen::Vector3f(float(xyz[v][0]), float(xyz[v][1]), float(xyz[v][2])));
    EXPECT_EQ(c.rgb(v), Eigen::Vector3f(0.25f, 1.f, 0.75f));
  }
}

TEST_F(PlyTest, LittleEndianDoublesAndIntegerTypes) {
  std::string b =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty double x\n"
      "property int8 y\nproperty uint32 z\nproperty ushort red\nproperty ushort green\n"
      "property ushort blue\nend_header\n";
  put<double>(&b, -0.125);
  put<std::int8_t>(&b, -100);
  put<std::uint32_t>(&b, 4000000000u);
  for (std::uint16_t v : {0, 65535, 32768}) put<std::uint16_t>(&b, v);
  const PointCloud c = read_ply(file("types.ply", b));
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.xyz(0), Eigen::Vector3f(-0.125f, -100.f, 4e9f));
  EXPECT_NEAR(c.rgb(0).y(), 1.f, 1e-7f);
  EXPECT_NEAR(c.rgb(0).z(), 32768.f / 65535.f, 1e-7f);
}

TEST_F(PlyTest, TruncatedFilesThrow) {
  const fs::path p = path("full.ply");
  write_ply(p, random_cloud(50, 4));
  const std::string bytes = slurp(p);
  expect_ply_error(file("cut.ply", bytes.substr(0, bytes.size() - 7)), "truncated");
  expect_ply_error(file("cut_header.ply", bytes.substr(0, 40)), "end_header");
  std::string ascii = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                      "property float y\nproperty float z\nend_header\n1 2 3\n4 5 6\n7 8\n";
  expect_ply_error(file("cut_ascii.ply", ascii), "truncated");
  // A huge declared count is refused before allocating for it.
  std::string huge = "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000000\n"
                     "property float x\nproperty float y\nproperty float z\nend_header\n";
  expect_ply_error(file("huge.ply", huge), "truncated");
  std::string list = "ply\nformat binary_little_endian 1.0\nelement face 1\n"
                     "property list uchar int vertex_indices\nelement vertex 0\n"
                     "property float x\nproperty float y\nproperty float z\nend_header\n";
  list.push_back(static_cast<char>(200));  // 200 indices promised, none present
  expect_ply_error(file("cut_list.ply", list), "truncated");
}

TEST_F(PlyTest, BadHeadersThrowNamingTheProblem) {
  expect_ply_error(file("magic.ply", "plx\nformat ascii 1.0\nend_header\n"), "bad magic");
  expect_ply_error(file("binary_junk.ply", std::string("\x89PNG\r\n\x1a\n", 8)), "bad magic");
  expect_ply_error(file("no_newline.ply", "solid ascii stl"), "bad magic");
  expect_ply_error(file("empty.ply", ""), "truncated header");
  expect_ply_error(file("format.ply",
                        "ply\nformat binary_middle_endian 1.0\nelement vertex 0\n"
                        "property float x\nend_header\n"),
                   "unsupported format 'binary_middle_endian'");
  expect_ply_error(file("noz.ply",
                        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                        "property float y\nend_header\n1 2\n"),
                   "no 'z'");
  expect_ply_error(file("type.ply",
                        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\n"
                        "end_header\n1\n"),
                   "unknown property type");
  expect_ply_error(file("novertex.ply", "ply\nformat ascii 1.0\nend_header\n"),
                   "no 'vertex' element");
  expect_ply_error(file("number.ply",
                        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                        "property float y\nproperty float z\nend_header\n1 two 3\n"),
                   "bad number 'two'");
  expect_ply_error(path("does_not_exist.ply"), "cannot open");
}

TEST_F(PlyTest, WriteErrorsArePlyErrors) {
  // Missing parent directories are created; an unwritable location is a PlyError.
  write_ply(path("new_dir") / "x.ply", random_cloud(2, 5));
  EXPECT_EQ(read_ply(path("new_dir") / "x.ply").size(), 2u);
  EXPECT_THROW(write_ply("/proc/reorient_no_such_dir/x.ply", random_cloud(2, 5)), PlyError);
}

TEST_F(PlyTest, MeshWithFaceColours) {
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  m.face_colors = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  const fs::path p = path("mesh.ply");
  write_mesh_ply(p, m);
  const std::string bytes = slurp(p);
  EXPECT_NE(bytes.find("element vertex 4\n"), std::string::npos);
  EXPECT_NE(bytes.find("element face 4\nproperty list uchar int vertex_indices\n"),
            std::string::npos);
  const std::size_t header = bytes.find("end_header\n") + 11;
  EXPECT_EQ(bytes.size() - header, 4u * 15 + 4u * 13);
  const PointCloud c = read_ply(p);  // vertices; the faces are skipped
  ASSERT_EQ(c.size(), 4u);
  const auto colors = per_vertex_colors(m);
  for (std::size_t v = 0; v < 4; ++v) {
    EXPECT_EQ(c.xyz(v), m.vertices[v]);
    EXPECT_LE((c.rgb(v) - colors[v]).cwiseAbs().maxCoeff(), 0.5f / 255 + 1e-6f);
  }
  EXPECT_LE((c.rgb(0) - Eigen::Vector3f(1, 1, 1) / 3).cwiseAbs().maxCoeff(), 0.5f / 255 + 1e-6f);
  // The face block: the last face is 3, 1, 2, 3 (uchar count, int32 indices).
  std::string last = bytes.substr(bytes.size() - 13);
  EXPECT_EQ(last[0], 3);
  std::int32_t idx[3];
  std::memcpy(idx, last.data() + 1, 12);
  EXPECT_EQ(idx[0], 1);
  EXPECT_EQ(idx[1], 2);
  EXPECT_EQ(idx[2], 3);
}

}  // namespace
}  // namespace reorient
