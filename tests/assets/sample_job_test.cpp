#include "engine/assets/sample_job.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "engine/geometry/cloud_codec.h"
#include "engine/core/error.h"
#include "engine/geometry/ply.h"
#include "engine/geometry/so3.h"
#include "tests/memory_context.h"

namespace reorient {
namespace {

namespace fs = std::filesystem;

// A RunContext that records everything and writes artifacts into a temporary directory.
/// A scratch context per test, removed afterwards; artifacts under root()/artifacts.
class FakeContext : public test::MemoryContext {
 public:
  explicit FakeContext(const std::string& tag)
      : test::MemoryContext(fs::temp_directory_path() / ("reorient_sample_" + tag + "_" +
                                                         std::to_string(::getpid())),
                            "artifacts") {}
  ~FakeContext() override { fs::remove_all(root()); }
};

AssetsSampleConfig small_config() {
  return config::parse<AssetsSampleConfig>(
      json{{"num_points", 300}, {"preview_size", 128}, {"orientation", {1, 0, 0, 0}}});
}

TEST(AssetsSample, WritesThePlyThePreviewAndTheSummary) {
  FakeContext ctx("basic");
  AssetsSampleConfig cfg = small_config();
  cfg.orientation = std::array<double, 4>{2.0, 0.0, 0.0, 2.0};  // 90 deg about z, unnormalised
  run_assets_sample(cfg, ctx);

  const PointCloud cloud = read_ply(ctx.artifacts_dir() / "cloud.ply");
  EXPECT_EQ(cloud.size(), 300u);
  const cv::Mat png = cv::imread((ctx.artifacts_dir() / "preview.png").string());
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.cols, 128);
  EXPECT_EQ(png.rows, 128);
  EXPECT_EQ(ctx.artifacts, (std::vector<std::string>{"cloud.ply", "preview.png"}));

  ASSERT_EQ(ctx.snapshots.size(), 2u);
  // The cloud for the 3D viewer: exactly the points of cloud.ply.
  const Snapshot& cl = ctx.snapshots[1];
  EXPECT_EQ(cl.kind, Snapshot::Kind::kCloud);
  EXPECT_EQ(cl.name, "cloud");
  const std::vector<PointCloud> decoded = decode_clouds(cl.bytes);
  ASSERT_EQ(decoded.size(), 1u);
  ASSERT_EQ(decoded[0].size(), cloud.size());
  EXPECT_NEAR((decoded[0].xyz(7) - cloud.xyz(7)).norm(), 0.f, 1e-5f);
  const Snapshot& snap = ctx.snapshots[0];
  EXPECT_EQ(snap.kind, Snapshot::Kind::kFrame);
  EXPECT_EQ(snap.mime, "image/png");
  std::ifstream in(ctx.artifacts_dir() / "preview.png", std::ios::binary);
  EXPECT_EQ(snap.bytes, std::string(std::istreambuf_iterator<char>(in), {}));

  ASSERT_FALSE(ctx.progress_values.empty());
  EXPECT_TRUE(std::is_sorted(ctx.progress_values.begin(), ctx.progress_values.end()));
  EXPECT_EQ(ctx.progress_values.back(), 1.0);

  const json& s = ctx.summary_json;
  EXPECT_EQ(s.at("object"), "rubiks_cube");
  EXPECT_EQ(s.at("num_points"), 300);
  const double h = std::sqrt(0.5);
  const std::array<double, 4> want{h, 0.0, 0.0, h};
  for (int k = 0; k < 4; ++k)
    EXPECT_NEAR(s.at("orientation_wxyz")[k].get<double>(), want[k], 1e-12);
  EXPECT_EQ(s.at("mesh_faces"), library_object("rubiks_cube").mesh.num_faces());
  EXPECT_DOUBLE_EQ(s.at("surface_area_m2").get<double>(),
                   surface_area(library_object("rubiks_cube").mesh));
  EXPECT_NEAR(s.at("surface_area_m2").get<double>(), 6 * 0.057 * 0.057, 0.02 * 6 * 0.057 * 0.057);
  EXPECT_DOUBLE_EQ(s.at("mass_kg").get<double>(), 0.094);
  Eigen::AlignedBox3f box;
  for (std::size_t i = 0; i < cloud.size(); ++i) box.extend(Eigen::Vector3f(cloud.xyz(i)));
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(s.at("bbox_min")[k].get<double>(), box.min()[k], 1e-6);
    EXPECT_NEAR(s.at("bbox_max")[k].get<double>(), box.max()[k], 1e-6);
    EXPECT_NEAR(s.at("centroid")[k].get<double>(), centroid(cloud)[k], 1e-6);
  }
}

// The same seed samples the same surface points; the orientation rotates them (active).
TEST(AssetsSample, RotatesTheSampledCloudByTheOrientation) {
  FakeContext a("identity"), b("rotated");
  AssetsSampleConfig cfg = small_config();
  cfg.object = "scissors";
  run_assets_sample(cfg, a);
  const so3::Quat q = so3::from_axis_angle(Eigen::Vector3d(1, 2, 3), 1.1);
  cfg.orientation = so3::to_wxyz(q);
  run_assets_sample(cfg, b);
  const PointCloud pa = read_ply(a.artifacts_dir() / "cloud.ply");
  const PointCloud pb = read_ply(b.artifacts_dir() / "cloud.ply");
  ASSERT_EQ(pa.size(), pb.size());
  const Eigen::Matrix3f r = q.toRotationMatrix().cast<float>();
  for (std::size_t i = 0; i < pa.size(); ++i) {
    ASSERT_LT((r * pa.xyz(i) - pb.xyz(i)).norm(), 1e-5f) << "point " << i;
    ASSERT_EQ(pa.rgb(i), pb.rgb(i)) << "point " << i;
  }
}

TEST(AssetsSample, RandomOrientationFollowsTheSeed) {
  auto orientation = [](int seed) {
    FakeContext ctx("seed" + std::to_string(seed));
    AssetsSampleConfig cfg = small_config();
    cfg.orientation.reset();
    cfg.seed = seed;
    run_assets_sample(cfg, ctx);
    return ctx.summary_json.at("orientation_wxyz");
  };
  EXPECT_EQ(orientation(4), orientation(4));
  EXPECT_NE(orientation(4), orientation(5));
}

TEST(AssetsSample, NormalisesIntoTheUnitSphereAndWritesAscii) {
  FakeContext ctx("normalise");
  AssetsSampleConfig cfg = small_config();
  cfg.object = "pear";
  cfg.normalise = true;
  cfg.ply_format = PlyFormat::kAscii;
  run_assets_sample(cfg, ctx);
  std::ifstream in(ctx.artifacts_dir() / "cloud.ply");
  std::string magic, format;
  std::getline(in, magic);
  std::getline(in, format);
  EXPECT_EQ(magic, "ply");
  EXPECT_EQ(format.rfind("format ascii", 0), 0u) << format;
  const PointCloud cloud = read_ply(ctx.artifacts_dir() / "cloud.ply");
  float max_norm = 0.f;
  for (std::size_t i = 0; i < cloud.size(); ++i) max_norm = std::max(max_norm, cloud.xyz(i).norm());
  EXPECT_NEAR(max_norm, 1.f, 1e-4f);
  EXPECT_LT(centroid(cloud).norm(), 1e-4f);
}

TEST(AssetsSample, SamplesAMeshFileAndReportsLoadFailures) {
  FakeContext ctx("mesh");
  const fs::path folder = ctx.root() / "tetra";
  fs::create_directories(folder);
  std::ofstream(folder / "t.obj") << "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\n"
                                     "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  AssetsSampleConfig cfg = small_config();
  cfg.mesh_path = (folder / "t.obj").string();
  run_assets_sample(cfg, ctx);
  EXPECT_EQ(ctx.summary_json.at("object"), "tetra");
  EXPECT_EQ(ctx.summary_json.at("mesh_faces"), 4);
  EXPECT_EQ(read_ply(ctx.artifacts_dir() / "cloud.ply").size(), 300u);

  cfg.mesh_path = (folder / "missing.obj").string();
  EXPECT_THROW(run_assets_sample(cfg, ctx), RunError);
  std::ofstream(folder / "bad.obj") << "v 0 0 0\nf 1 2 3\n";
  cfg.mesh_path = (folder / "bad.obj").string();
  try {
    run_assets_sample(cfg, ctx);
    ADD_FAILURE() << "expected RunError";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
}

// --- config ----------------------------------------------------------------------------------

std::string error_field(const json& j) {
  try {
    config::parse<AssetsSampleConfig>(j, "config");
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "(accepted)";
}

TEST(AssetsSampleConfig, DefaultsAndSchema) {
  const AssetsSampleConfig c = config::parse<AssetsSampleConfig>(json::object());
  EXPECT_EQ(c.object, "rubiks_cube");
  EXPECT_FALSE(c.mesh_path);
  EXPECT_FALSE(c.orientation);
  EXPECT_EQ(c.seed, 0);
  EXPECT_EQ(c.num_points, 1024);
  EXPECT_FALSE(c.normalise);
  EXPECT_EQ(c.ply_format, PlyFormat::kBinary);
  EXPECT_EQ(c.preview_size, 480);
  const json schema = config::schema<AssetsSampleConfig>();
  EXPECT_EQ(schema["properties"]["object"]["enum"].size(), object_names().size());
  EXPECT_TRUE(schema["properties"]["orientation"]["nullable"].get<bool>());
  const json round_trip = config::to_json(config::parse<AssetsSampleConfig>(
      json{{"object", "pear"}, {"orientation", {0, 1, 0, 0}}, {"mesh_path", "/x.obj"}}));
  EXPECT_EQ(round_trip["object"], "pear");
  EXPECT_EQ(round_trip["orientation"], json({0.0, 1.0, 0.0, 0.0}));
  EXPECT_EQ(round_trip["mesh_path"], "/x.obj");
}

TEST(AssetsSampleConfig, RejectsBadValuesNamingTheField) {
  EXPECT_EQ(error_field({{"num_points", 0}}), "config.num_points");
  EXPECT_EQ(error_field({{"num_points", 1000001}}), "config.num_points");
  EXPECT_EQ(error_field({{"num_points", 2.5}}), "config.num_points");
  EXPECT_EQ(error_field({{"object", "banana"}}), "config.object");
  EXPECT_EQ(error_field({{"orientation", {0, 0, 0, 0}}}), "config.orientation");
  EXPECT_EQ(error_field({{"orientation", {1, 0, 0}}}), "config.orientation");
  EXPECT_EQ(error_field({{"orientation", {1, 0, "x", 0}}}), "config.orientation[2]");
  EXPECT_EQ(error_field({{"ply_format", "xml"}}), "config.ply_format");
  EXPECT_EQ(error_field({{"preview_size", 32}}), "config.preview_size");
  EXPECT_EQ(error_field({{"preview_size", 4096}}), "config.preview_size");
  EXPECT_EQ(error_field({{"seed", -1}}), "config.seed");
  EXPECT_EQ(error_field({{"mesh_path", ""}}), "config.mesh_path");
  EXPECT_EQ(error_field({{"normalise", 1}}), "config.normalise");
  EXPECT_EQ(error_field({{"points", 10}}), "config.points");
  EXPECT_EQ(error_field({{"num_points", 1}, {"orientation", nullptr}, {"mesh_path", nullptr}}),
            "(accepted)");
}

}  // namespace
}  // namespace reorient
