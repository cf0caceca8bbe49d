#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "engine/assets/objects.h"
#include "engine/core/rng.h"
#include "engine/geometry/mesh.h"

namespace reorient {
namespace {

namespace fs = std::filesystem;

const Eigen::Vector3f kFallback(0.25f, 0.5f, 0.75f);

// A fresh directory per test, removed afterwards.
class ObjLoader : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("reorient_obj_" + std::string(info->name()) + "_" + std::to_string(::getpid())) /
           "widget";
    fs::remove_all(dir_.parent_path());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_.parent_path()); }

  fs::path write(const std::string& name, const std::string& text) const {
    std::ofstream(dir_ / name) << text;
    return dir_ / name;
  }
  // Expects load_obj to throw a MeshLoadError naming the file and `line`.
  void expect_error(const fs::path& file, int line, const std::string& fragment) const {
    try {
      std::vector<std::string> warnings;
      load_obj(file, &warnings);
      ADD_FAILURE() << "expected MeshLoadError for " << file;
    } catch (const MeshLoadError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(file.string()), std::string::npos) << what;
      EXPECT_NE(what.find("line " + std::to_string(line) + ":"), std::string::npos) << what;
      EXPECT_NE(what.find(fragment), std::string::npos) << what;
    }
  }

  fs::path dir_;
};

const char* kSquare =
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1\n"
    "vt 0.1 0.1\nvt 0.9 0.1\nvt 0.9 0.9\nvt 0.1 0.9\n"
    "vn 0 0 1\n";

TEST_F(ObjLoader, ParsesEveryFaceFormAndFanTriangulates) {
  const fs::path obj = write("shape.obj", std::string("# comment\no shape\n") + kSquare +
                                              "g top\ns 1\n"
                                              "f 1 2 3 4\n"            // quad: 2 triangles
                                              "f 1/1 2/2 5/3\n"        // v/vt
                                              "f 2//1 3//1 5//1\n"     // v//vn
                                              "f 3/3/1 4/4/1 5/1/1\n"  // v/vt/vn
                                              "f -2 -1 -5   # trailing comment\n"
                                              "f 1 2 3 4 5\n");  // pentagon: 3 triangles
  std::vector<std::string> warnings;
  const ObjectModel m = load_obj(obj, &warnings, kFallback);
  EXPECT_TRUE(warnings.empty()) << warnings.front();
  EXPECT_EQ(m.name, "widget");
  EXPECT_EQ(m.mass_kg, 0.0);
  ASSERT_EQ(m.mesh.vertices.size(), 5u);
  EXPECT_EQ(m.mesh.vertices[4], Eigen::Vector3f(0.5f, 0.5f, 1.f));
  const std::vector<Eigen::Vector3i> want = {{0, 1, 2}, {0, 2, 3}, {0, 1, 4}, {1, 2, 4}, {2, 3, 4},
                                             {3, 4, 0}, {0, 1, 2}, {0, 2, 3}, {0, 3, 4}};
  EXPECT_EQ(m.mesh.faces, want);
  // No material at all: everything is the fallback colour, no texture.
  EXPECT_FALSE(m.mesh.texture);
  EXPECT_EQ(color_at(m.mesh, 3, 0.2f, 0.2f), kFallback);
  EXPECT_EQ(m.mesh.default_color, kFallback);
  EXPECT_EQ(m.extents, Eigen::Vector3f(1.f, 1.f, 1.f));
}

TEST_F(ObjLoader, ReadsVertexColoursAndTheUrdfMass) {
  write("model.urdf", "<robot><link><inertial><mass value=\".25\"/></inertial></link></robot>");
  const fs::path obj = write("c.obj", "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n");
  std::vector<std::string> warnings;
  const ObjectModel m = load_obj(obj, &warnings, kFallback);
  EXPECT_DOUBLE_EQ(m.mass_kg, 0.25);
  ASSERT_EQ(m.mesh.vertex_colors.size(), 3u);
  EXPECT_TRUE(color_at(m.mesh, 0, 1.f, 0.f).isApprox(Eigen::Vector3f(0.f, 1.f, 0.f)));
}

TEST_F(ObjLoader, AppliesKdAndTheTextureOfEachFacesMaterial) {
  // Texture: left half pure red, right half pure blue (checks the BGR -> RGB conversion).
  cv::Mat img(8, 8, CV_8UC3, cv::Scalar(0, 0, 255));       // BGR red
  img(cv::Rect(4, 0, 4, 8)).setTo(cv::Scalar(255, 0, 0));  // BGR blue
  ASSERT_TRUE(cv::imwrite((dir_ / "tex.png").string(), img));
  write("m.mtl",
        "newmtl flat\nKd 0 1 0\n"
        "newmtl textured\nKd 0.5 0.5 0.5\nmap_Kd -s 1 1 1 tex.png\n");
  const fs::path obj = write("m.obj", std::string("mtllib m.mtl\n") + kSquare +
                                          "f 1 2 5\n"  // no material yet
                                          "usemtl flat\nf 2 3 5\n"
                                          "usemtl textured\nf 1/1 2/1 5/4\n"  // u = 0.1: red
                                          "f 2/2 3/3 5/2\n"                   // u = 0.9: blue
                                          "f 3 4 5\n");                       // no uvs: its Kd
  std::vector<std::string> warnings;
  const ObjectModel m = load_obj(obj, &warnings, kFallback);
  ASSERT_TRUE(m.mesh.texture);
  EXPECT_EQ(m.mesh.texture->width, 8);
  EXPECT_EQ(color_at(m.mesh, 0, 0.3f, 0.3f), kFallback);
  EXPECT_EQ(color_at(m.mesh, 1, 0.3f, 0.3f), Eigen::Vector3f(0.f, 1.f, 0.f));
  EXPECT_TRUE(color_at(m.mesh, 2, 0.3f, 0.3f).isApprox(Eigen::Vector3f(1.f, 0.f, 0.f)));
  EXPECT_TRUE(color_at(m.mesh, 3, 0.3f, 0.3f).isApprox(Eigen::Vector3f(0.f, 0.f, 1.f)));
  EXPECT_TRUE(color_at(m.mesh, 4, 0.3f, 0.3f).isApprox(Eigen::Vector3f(0.5f, 0.5f, 0.5f)));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("without texture coordinates"), std::string::npos) << warnings[0];
}

TEST_F(ObjLoader, KeepsTheFirstOfSeveralTextures) {
  ASSERT_TRUE(
      cv::imwrite((dir_ / "a.png").string(), cv::Mat(4, 4, CV_8UC3, cv::Scalar(0, 255, 0))));
  ASSERT_TRUE(
      cv::imwrite((dir_ / "b.png").string(), cv::Mat(4, 4, CV_8UC3, cv::Scalar(255, 0, 0))));
  write("m.mtl", "newmtl a\nmap_Kd a.png\nnewmtl b\nKd 1 1 0\nmap_Kd b.png\n");
  const fs::path obj = write("m.obj", std::string("mtllib m.mtl\n") + kSquare +
                                          "usemtl a\nf 1/1 2/2 5/3\nusemtl b\nf 2/1 3/2 5/3\n");
  std::vector<std::string> warnings;
  const ObjectModel m = load_obj(obj, &warnings, kFallback);
  ASSERT_TRUE(m.mesh.texture);
  EXPECT_TRUE(color_at(m.mesh, 0, 0.3f, 0.3f).isApprox(Eigen::Vector3f(0.f, 1.f, 0.f)));
  EXPECT_EQ(color_at(m.mesh, 1, 0.3f, 0.3f), Eigen::Vector3f(1.f, 1.f, 0.f));  // b's Kd
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("several textures"), std::string::npos) << warnings[0];
}

TEST_F(ObjLoader, MissingLibraryOrTextureWarnsAndFallsBack) {
  const fs::path no_lib =
      write("a.obj", std::string("mtllib gone.mtl\nusemtl x\n") + kSquare + "f 1/1 2/2 3/3\n");
  std::vector<std::string> warnings;
  ObjectModel m = load_obj(no_lib, &warnings, kFallback);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("gone.mtl"), std::string::npos) << warnings[0];
  EXPECT_FALSE(m.mesh.texture);
  EXPECT_EQ(color_at(m.mesh, 0, 0.3f, 0.3f), kFallback);

  write("b.mtl", "newmtl x\nKd 1 0 0\nmap_Kd missing.png\n");
  const fs::path no_tex =
      write("b.obj", std::string("mtllib b.mtl\nusemtl x\n") + kSquare + "f 1/1 2/2 3/3\n");
  warnings.clear();
  m = load_obj(no_tex, &warnings, kFallback);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("missing.png"), std::string::npos) << warnings[0];
  EXPECT_FALSE(m.mesh.texture);
  EXPECT_EQ(color_at(m.mesh, 0, 0.3f, 0.3f), kFallback);
}

TEST_F(ObjLoader, BrokenFilesNameTheFileAndLine) {
  expect_error(write("index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 9\n"), 5, "index 9");
  expect_error(write("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"), 4, "index 0");
  expect_error(write("neg.obj", "v 0 0 0\nv 1 0 0\nf -1 -2 -3\n"), 3, "index -3");
  expect_error(write("vt.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n"), 5,
               "texture index 2");
  expect_error(write("number.obj", "v 0 0 0\nv 1 abc 0\n"), 2, "bad vertex");
  expect_error(write("nan.obj", "v 0 0 0\nv 1 nan 0\n"), 2, "bad vertex");
  expect_error(write("short.obj", "v 0 0 0\nv 1 0\n"), 2, "bad vertex");
  expect_error(write("token.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2x 3\n"), 4, "2x");
  expect_error(write("two.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n"), 3, "at least 3");
  expect_error(write("mixed.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2 3\n"), 5, "mixes");
  expect_error(write("empty.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"), 3, "no faces");
  const fs::path mtl = write("bad.mtl", "newmtl x\nKd 1 zero 0\n");
  try {
    std::vector<std::string> warnings;
    load_obj(write("ok.obj", "mtllib bad.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), &warnings);
    ADD_FAILURE() << "expected MeshLoadError for the broken MTL";
  } catch (const MeshLoadError& e) {
    EXPECT_NE(std::string(e.what()).find(mtl.string() + "', line 2:"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(load_obj(dir_ / "does_not_exist.obj", nullptr), MeshLoadError);
}

// --- the real YCB meshes in ../shared/ycb -------------------------------------------------------

fs::path ycb_dir() { return fs::path(REORIENT_SHARED_DIR) / "ycb"; }

#define SKIP_WITHOUT_YCB()    \
  if (!fs::exists(ycb_dir())) \
  GTEST_SKIP() << "no YCB meshes at " << ycb_dir() << " (REORIENT_SHARED_DIR/ycb is absent)"

// The share of `n` surface samples whose colour is not the fallback colour.
double share_not_fallback(const Mesh& mesh, int n) {
  Rng rng(3);
  const PointCloud cloud = sample_surface(mesh, n, rng);
  int other = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    other += (cloud.rgb(i) - kFallback).cwiseAbs().maxCoeff() > 0.02f ? 1 : 0;
  return static_cast<double>(other) / n;
}

TEST(YcbMeshes, ScissorsLoadWithTheirTextureAndUrdfMass) {
  SKIP_WITHOUT_YCB();
  const fs::path path = ycb_dir() / "YcbScissors" / "textured_simple_reoriented.obj";
  std::vector<std::string> warnings;
  const auto t0 = std::chrono::steady_clock::now();
  const ObjectModel m = load_obj(path, &warnings, kFallback);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "[ timing ] load_obj(" << path.filename().string() << "): " << ms << " ms ("
            << m.mesh.vertices.size() << " vertices, " << m.mesh.faces.size() << " faces)\n";
  ::testing::Test::RecordProperty("scissors_load_ms", std::to_string(ms));
  EXPECT_TRUE(warnings.empty()) << warnings.front();
  EXPECT_EQ(m.name, "YcbScissors");
  EXPECT_DOUBLE_EQ(m.mass_kg, 0.082);
  EXPECT_EQ(m.mesh.vertices.size(), 7860u);
  EXPECT_EQ(m.mesh.faces.size(), 15728u);
  ASSERT_TRUE(m.mesh.texture);
  EXPECT_GT(m.mesh.texture->width, 0);
  EXPECT_GT(share_not_fallback(m.mesh, 3000), 0.95);
  // The YCB scissors: about 204 x 87 x 19.5 mm.
  const Eigen::Vector3f size = bounding_box(m.mesh).sizes() * 1e3f;
  EXPECT_NEAR(size.x(), 203.9f, 2.f);
  EXPECT_NEAR(size.y(), 87.2f, 2.f);
  EXPECT_NEAR(size.z(), 19.5f, 2.f);
}

TEST(YcbMeshes, TunaCanWithoutMaterialWarnsAndUsesTheFallback) {
  SKIP_WITHOUT_YCB();
  std::vector<std::string> warnings;
  const auto t0 = std::chrono::steady_clock::now();
  const ObjectModel m =
      load_obj(ycb_dir() / "007_tuna_fish_can" / "textured.obj", &warnings, kFallback);
  // 1.6 MB of text and no texture to decode: parsing alone takes ~15 ms.
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("material.mtl"), std::string::npos) << warnings[0];
  EXPECT_EQ(m.name, "007_tuna_fish_can");
  EXPECT_FALSE(m.mesh.texture);
  EXPECT_EQ(share_not_fallback(m.mesh, 2000), 0.0);
  EXPECT_EQ(m.mass_kg, 0.0);  // no model.urdf beside it
  const Eigen::Vector3f size = bounding_box(m.mesh).sizes() * 1e3f;
  EXPECT_NEAR(size.x(), 85.6f, 1.f);
  EXPECT_NEAR(size.z(), 33.5f, 1.f);
}

TEST(YcbMeshes, BananaAndMarkerLoad) {
  SKIP_WITHOUT_YCB();
  std::vector<std::string> warnings;
  const ObjectModel banana =
      load_obj(ycb_dir() / "YcbBanana" / "textured_simple_reoriented.obj", &warnings, kFallback);
  EXPECT_TRUE(warnings.empty());
  EXPECT_DOUBLE_EQ(banana.mass_kg, 0.066);
  EXPECT_GT(share_not_fallback(banana.mesh, 2000), 0.95);
  const ObjectModel marker =
      load_obj(ycb_dir() / "040_large_marker" / "textured.obj", &warnings, kFallback);
  EXPECT_EQ(warnings.size(), 1u);
  EXPECT_NEAR(bounding_box(marker.mesh).sizes().y(), 0.121f, 0.002f);
}

}  // namespace
}  // namespace reorient
