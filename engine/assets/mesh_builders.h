// Closed-mesh primitives the procedural objects are built from (internal to engine/assets).
//
// Every builder returns a closed, outward-facing (counter-clockwise seen from outside) mesh
// whose vertices are shared between adjacent faces, so edge_report() finds no boundary edge
// even without welding. Units are whatever the caller passes (the objects use metres).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <vector>

#include "engine/geometry/mesh.h"

namespace reorient::mesh_build {

/// A planar polygon: (x, y) points, either orientation, no repeated closing point.
using Polygon = std::vector<Eigen::Vector2f>;
/// A profile for revolve(): (r, z) points.
using Profile = std::vector<Eigen::Vector2f>;

// --- bodies -----------------------------------------------------------------------------------

/// Surface of revolution about +z. `profile` runs from a point on the axis (r = 0, the bottom
/// pole) to another point on the axis (the top pole); interior points have r > 0. A flat cap is
/// a profile segment at constant z. `segments` >= 3 points per ring, the first at angle `phase`
/// (rad, from +x towards +y). Faces are ordered ring by ring from the bottom.
Mesh revolve(const Profile& profile, int segments, float phase = 0.f);

/// The surface of the axis-aligned box [xs.front, xs.back] x [ys...] x [zs...], each side split
/// along the grid lines xs, ys, zs (strictly increasing, at least two values each).
Mesh grid_box(const std::vector<float>& xs, const std::vector<float>& ys,
              const std::vector<float>& zs);

/// A box of `size` centred at the origin, one quad per side.
Mesh box(const Eigen::Vector3f& size);

/// Rounds the edges and corners of a box-shaped grid mesh centred at the origin with half-size
/// `half`: every vertex outside the inner box (half - radius) moves onto the sphere of `radius`
/// around its nearest inner-box point. The grid must have lines at +-(half - radius).
void round_box_edges(Mesh* mesh, const Eigen::Vector3f& half, float radius);

/// A box of `size` centred at the origin with edges rounded to `radius`, `steps` quads across
/// each rounded band.
Mesh rounded_box(const Eigen::Vector3f& size, float radius, int steps);

/// A cylinder about +z of `radius` from z0 to z1 with flat caps.
Mesh cylinder(float radius, float z0, float z1, int segments);

/// An ellipsoid centred at the origin, semi-axes `radii`, `rings` >= 2 latitude bands.
Mesh ellipsoid(const Eigen::Vector3f& radii, int rings, int segments);

/// A capsule about +z: a cylinder of `radius` from z0 to z1 with hemispherical ends beyond.
Mesh capsule(float radius, float z0, float z1, int rings, int segments);

// --- planar polygons --------------------------------------------------------------------------

/// Twice the signed area (positive for counter-clockwise).
float signed_area2(const Polygon& p);

/// `n` points of the ellipse centre + (rx cos t, ry sin t), t from `start` counter-clockwise.
Polygon ellipse(const Eigen::Vector2f& centre, const Eigen::Vector2f& radii, int n,
                float start = 0.f);

/// Points of the elliptical arc from angle t0 to t1 (rad, either direction), ends included.
Polygon arc(const Eigen::Vector2f& centre, const Eigen::Vector2f& radii, float t0, float t1, int n);

/// Triangulates a polygon with holes by ear clipping (holes joined to the outline by bridges).
/// The loops are the outline first, then the holes, in any orientation, none touching another.
/// Indices refer to the points of all loops concatenated; triangles are counter-clockwise.
/// Uses only the given points. Throws std::invalid_argument for fewer than 3 outline points.
std::vector<Eigen::Vector3i> triangulate(const std::vector<Polygon>& loops);

/// A raised part on a prism face: `outline` (strictly inside the prism's top/bottom face, away
/// from its holes) extruded `top` above z1 and/or `bottom` below z0 (0: none on that side).
struct Boss {
  Polygon outline;
  float top = 0.f;
  float bottom = 0.f;
};

/// A prism: the polygon `outer` with `holes` swept from z0 to z1 (z0 < z1), bosses joined to
/// its faces without internal surfaces.
Mesh extrude(const Polygon& outer, const std::vector<Polygon>& holes, float z0, float z1,
             const std::vector<Boss>& bosses = {});

// --- placement and colour ---------------------------------------------------------------------

/// Moves every vertex v to f(v).
void deform(Mesh* mesh, const std::function<Eigen::Vector3f(const Eigen::Vector3f&)>& f);

/// Translates the mesh so that its bounding-box centre is the origin.
void centre_on_bbox(Mesh* mesh);

/// A rotation matrix mapping the unit vectors x, y, z to the columns (a, b, a x b).
Eigen::Matrix3f frame(const Eigen::Vector3f& x_to, const Eigen::Vector3f& y_to);

using FacePaint =
    std::function<Eigen::Vector3f(const Eigen::Vector3f& centroid, const Eigen::Vector3f& normal)>;
/// Sets face_colors from the face centroid and unit normal (clears vertex colours).
void paint_faces(Mesh* mesh, const FacePaint& paint);

/// Sets vertex_colors from the vertex position (clears face colours).
void paint_vertices(Mesh* mesh,
                    const std::function<Eigen::Vector3f(const Eigen::Vector3f&)>& paint);

/// A width x height texture whose pixel centred at (u, v) (OBJ convention: v = 0 at the
/// bottom row) is paint(u, v).
std::shared_ptr<const Texture> paint_texture(
    int width, int height, const std::function<Eigen::Vector3f(const Eigen::Vector2f&)>& paint);

/// Texture coordinates projected along z: the xy rectangle `region` maps onto the uv rectangle
/// `uv_box`, one uv per vertex, face_uvs = faces; sets `texture` and clears the other colour
/// channels. `region` must contain the mesh's xy extent.
void planar_uvs(Mesh* mesh, const Eigen::AlignedBox2f& region, const Eigen::AlignedBox2f& uv_box,
                std::shared_ptr<const Texture> texture);

/// Mixes a and b: (1 - t) a + t b, t clamped to [0, 1].
Eigen::Vector3f mix(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float t);
/// Hermite smoothstep of x between e0 and e1.
float smoothstep(float e0, float e1, float x);
/// An 8-bit-style colour: rgb(255, 128, 0) -> (1, 0.5, 0).
Eigen::Vector3f rgb255(int r, int g, int b);

}  // namespace reorient::mesh_build
