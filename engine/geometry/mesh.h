// Coloured triangle meshes and area-weighted surface sampling.
//
// Colour sources, in the order sampling uses them: a texture (with per-corner UVs), per-vertex
// colours (interpolated), per-face colours, and otherwise `default_color`. Colours are rgb in [0, 1].
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "engine/core/rng.h"
#include "engine/geometry/point_cloud.h"

namespace reorient {

/// An 8-bit RGB image, row-major, row 0 at the top (as image files store it).
struct Texture {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  ///< width * height * 3

  /// Bilinear lookup at (u, v) in OBJ convention (v = 0 at the bottom row), wrapping (repeat).
  Eigen::Vector3f sample(float u, float v) const;
};

struct Mesh {
  std::vector<Eigen::Vector3f> vertices;  ///< metres
  std::vector<Eigen::Vector3i> faces;     ///< counter-clockwise seen from outside

  std::vector<Eigen::Vector3f> vertex_colors;  ///< empty, or one per vertex
  std::vector<Eigen::Vector3f> face_colors;    ///< empty, or one per face
  std::vector<Eigen::Vector2f> uvs;            ///< texture coordinates
  /// Empty, or one uv-index triple per face; a triple of -1 marks a face without texture
  /// coordinates (it takes its colour from the next source down, as append() produces when
  /// only one side is textured).
  std::vector<Eigen::Vector3i> face_uvs;
  std::shared_ptr<const Texture> texture;      ///< null when untextured
  Eigen::Vector3f default_color{0.6f, 0.6f, 0.6f};

  std::size_t num_faces() const { return faces.size(); }

  /// Throws std::invalid_argument naming the problem (index out of range, size mismatch).
  void check() const;
};

/// Append `b` to `a` (indices shifted; colour channels kept consistent, filling what one side
/// lacks from its default/face colours; textures: `a` may hold at most one texture overall).
void append(Mesh* a, const Mesh& b);

/// Apply x -> R x + t to every vertex.
void transform(Mesh* mesh, const Eigen::Matrix3f& R, const Eigen::Vector3f& t);

double surface_area(const Mesh& mesh);
/// Signed enclosed volume (divergence theorem); positive for outward-facing triangles.
double volume(const Mesh& mesh);
/// Centre of mass of the enclosed solid of uniform density.
Eigen::Vector3d solid_centroid(const Mesh& mesh);
Eigen::AlignedBox3f bounding_box(const Mesh& mesh);

/// Edge statistics for "watertight-ish" checks: how many undirected edges are used by exactly
/// one face (boundary) and by more than two (non-manifold), after welding vertices closer
/// than `weld_tolerance` metres.
struct EdgeReport {
  std::size_t edges = 0;
  std::size_t boundary = 0;
  std::size_t non_manifold = 0;
};
EdgeReport edge_report(const Mesh& mesh, float weld_tolerance = 1e-6f);

/// Colour of face f at barycentric coordinates (b1, b2) (b0 = 1 - b1 - b2).
Eigen::Vector3f color_at(const Mesh& mesh, std::size_t f, float b1, float b2);

/// One colour per vertex: the vertex colours when present; otherwise the mean over the
/// vertex's face corners of the texture at the corner's uv (textured faces), of the face colour,
/// or of default_color; default_color for a vertex no face uses.
std::vector<Eigen::Vector3f> per_vertex_colors(const Mesh& mesh);

/// n points uniformly distributed over the surface (faces chosen proportionally to area,
/// uniform barycentric coordinates), coloured by color_at. Deterministic for a given rng state.
/// Throws std::invalid_argument for a mesh with zero area.
PointCloud sample_surface(const Mesh& mesh, std::size_t n, Rng& rng);

}  // namespace reorient
