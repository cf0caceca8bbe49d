// PLY read/write for point clouds: x y z as float32, red green blue as uint8 (rgb in [0,1] is
// scaled by 255 and rounded). Reading accepts ascii, binary_little_endian and binary_big_endian,
// any numeric property types, extra properties (ignored) and files without colour (rgb = 0.6).
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>

#include "engine/geometry/mesh.h"
#include "engine/geometry/point_cloud.h"

namespace reorient {

enum class PlyFormat { kBinary, kAscii };

/// Thrown for unreadable or malformed files; the message names the file and what is wrong.
struct PlyError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

void write_ply(const std::filesystem::path& path, const PointCloud& cloud,
               PlyFormat format = PlyFormat::kBinary);
PointCloud read_ply(const std::filesystem::path& path);

/// A mesh with per-vertex colours (face colours are pushed to vertices) as binary PLY.
void write_mesh_ply(const std::filesystem::path& path, const Mesh& mesh);

}  // namespace reorient
