// PLY read/write for point clouds: x y z as float32, red green blue as uint8 (rgb in [0,1] is
// scaled by 255 and rounded). Reading accepts ascii, binary_little_endian and binary_big_endian,
// any numeric property types, extra properties (ignored) and files without colour (rgb = 0.6).
//
// Reading details: the vertex element needs x, y, z (any numeric type); red/green/blue (also
// r/g/b, diffuse_red/...) are read when all three exist: float/double as 0..1, 16-bit integers
// /65535, other integers /255, clamped to [0, 1]. Other properties and elements (face lists
// included) are skipped. Writes are atomic: `<path>.tmp` is written, fsync'ed and renamed.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>

#include "engine/core/config.h"
#include "engine/geometry/mesh.h"
#include "engine/geometry/point_cloud.h"

namespace reorient {

enum class PlyFormat { kBinary, kAscii };
REORIENT_ENUM_NAMES(PlyFormat, {PlyFormat::kBinary, "binary"}, {PlyFormat::kAscii, "ascii"})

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
