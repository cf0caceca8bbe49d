// Rendered datasets: fused partial clouds of library objects with the orientation and position
// each was rendered at (dataset.render writes them, encoder.finetune and evaluations read them).
//
// rendered_clouds.bin (little-endian):
//   char[8] "RRCLOUD1"; u32 num_samples; u32 num_points N; u32 num_objects;
//   num_objects x (u32 length, bytes name);
//   num_samples x (u32 object index; u32 visible rows; f64[4] orientation wxyz (object -> world);
//                  f32[3] object position (m); f32[N*6] cloud x y z r g b (world frame, rows
//                  [0, visible) rendered points, the rest padding); u8[N] validity mask).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/geometry/point_cloud.h"
#include "engine/geometry/so3.h"

namespace reorient {

struct RenderedSample {
  int object = 0;
  std::size_t visible = 0;
  so3::Quat orientation = so3::Quat::Identity();
  Eigen::Vector3f position = Eigen::Vector3f::Zero();
  PointCloud cloud;
  std::vector<std::uint8_t> mask;
};

struct RenderedDataset {
  std::vector<std::string> objects;
  std::size_t num_points = 0;
  std::vector<RenderedSample> samples;
};

/// Atomic write / read of the format above. Throws RunError naming the file on a bad file.
void write_rendered_dataset(const std::filesystem::path& path, const RenderedDataset& data);
RenderedDataset read_rendered_dataset(const std::filesystem::path& path);

}  // namespace reorient
