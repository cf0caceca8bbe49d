#include "engine/geometry/rendered_dataset.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "engine/core/error.h"
#include "engine/core/fs.h"
#include "engine/core/rng.h"

namespace reorient {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("reorient_rendered_dataset_" + name + "_" +
                                                  std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

TEST(RenderedDataset, RoundTripsAndRejectsBadFiles) {
  RenderedDataset d;
  d.objects = {"pear", "peach"};
  d.num_points = 4;
  Rng rng(1);
  for (int i = 0; i < 3; ++i) {
    RenderedSample s;
    s.object = i % 2;
    s.visible = static_cast<std::size_t>(i);
    s.orientation = so3::random_uniform(rng);
    s.position = {0.1f * i, 0, 0.5f};
    s.cloud = PointCloud(4);
    for (std::size_t k = 0; k < s.cloud.values().size(); ++k) s.cloud.values()[k] = 0.01f * k + i;
    s.mask = {1, i > 1, 0, 0};
    d.samples.push_back(s);
  }
  const fs::path dir = temp_dir("roundtrip");
  fs::create_directories(dir);
  write_rendered_dataset(dir / "d.bin", d);
  const RenderedDataset r = read_rendered_dataset(dir / "d.bin");
  ASSERT_EQ(r.samples.size(), 3u);
  EXPECT_EQ(r.objects, d.objects);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(r.samples[i].object, d.samples[i].object);
    EXPECT_EQ(r.samples[i].visible, d.samples[i].visible);
    EXPECT_LT(so3::geodesic(r.samples[i].orientation, d.samples[i].orientation), 1e-12);
    EXPECT_EQ(r.samples[i].cloud.values(), d.samples[i].cloud.values());
    EXPECT_EQ(r.samples[i].mask, d.samples[i].mask);
  }
  std::string bytes = read_file(dir / "d.bin");
  write_file_atomic(dir / "cut.bin", bytes.substr(0, bytes.size() - 3));
  EXPECT_THROW(read_rendered_dataset(dir / "cut.bin"), RunError);
  write_file_atomic(dir / "bad.bin", "XXXXXXXX" + bytes.substr(8));
  EXPECT_THROW(read_rendered_dataset(dir / "bad.bin"), RunError);
  EXPECT_THROW(read_rendered_dataset(dir / "missing.bin"), RunError);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace reorient
