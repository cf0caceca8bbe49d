// Error-bounded simplification of a triangle mesh, for the sensor cameras' level of detail.
//
// The library's scanned and procedural meshes are tessellated far below the sensors' pixel
// (18 000 triangles for a 7 cm peach, ~3 mm per pixel at the in-hand distance), and a software
// rasteriser's cost follows the triangle count. simplify() removes vertices by half-edge
// collapses (a vertex moves onto a neighbour, so every kept vertex keeps its position and colour)
// in order of Garland & Heckbert's quadric error: the root of the summed squared distances from
// the new position to the planes of the original faces around the merged vertices. A collapse is
// taken only while that error is at most `max_error`, which bounds how far the surface moves
// (measured in the tests as a two-sided sampled distance).
//
// Kept as they are: vertices on open boundaries, on non-manifold edges, on edges between faces
// of different face colours and on edges whose vertex colours differ by more than
// `max_color_step` (so colour regions and steps keep their outlines). Rejected: collapses that
// would fold a face (its normal turning by more than acos(min_normal_cos)), make a non-manifold
// edge (the link condition) or join vertex colours further apart than `max_color_step`.
// Textured meshes are returned unchanged (their per-corner uvs would need seam handling).
#pragma once

#include <cstddef>

#include "engine/geometry/mesh.h"

namespace reorient {

struct SimplifyOptions {
  double max_error = 5e-4;       ///< m, > 0
  double min_normal_cos = 0.5;   ///< in (-1, 1): reject a collapse turning a face more than 60 deg
  double max_color_step = 0.08;  ///< rgb distance in [0, sqrt 3]: a colour step that is kept
};

struct SimplifyReport {
  std::size_t faces_before = 0, faces_after = 0;
  std::size_t vertices_before = 0, vertices_after = 0;
  bool textured = false;  ///< true: the mesh was textured and returned unchanged
};

/// Throws std::invalid_argument for a bad mesh (Mesh::check) or bad options.
Mesh simplify(const Mesh& mesh, const SimplifyOptions& options, SimplifyReport* report = nullptr);

}  // namespace reorient
