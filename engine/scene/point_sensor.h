// A depth sensor on the CPU, for machines without a GPU (the "points" back-end of the vision
// observation; "render" is the EGL rasteriser). The idea: a camera image of a closed surface is,
// per pixel, the surface point nearest the camera along that pixel's ray. So instead of
// rasterising triangles we sample each mesh's surface densely once (at construction: points with
// their face normal and colour, spaced well under a pixel's footprint at the rig's distance),
// pose the samples every step, drop those facing away from the camera (back faces: they are
// never visible on a closed surface, and culling them keeps a sparse pixel from showing the far
// side), and keep per pixel of a width x height depth buffer the nearest object sample and the
// nearest hand sample (per cell of 2x2 pixels by default, from sparser samples: the hand only
// hides). An object sample is seen when it is nearer than every hand sample of its pixel's
// cell: that gives self-occlusion (concave parts) and finger occlusion. The output is one
// world point per seen pixel with the sample's exact surface position and colour -- the same
// set of pixels the renderer's segmentation gives, within half a pixel of its ray hits
// (tests/scene/point_sensor_test.cpp bounds the difference on in-hand states).
//
// Cost: only pixels inside the object's projected bounding sphere are cleared and read, and a
// part of the hand is projected only when its bounding sphere overlaps that rectangle and
// reaches in front of the object's far side. The object sits in the palm with fingers around
// it, so most links pass the link-level test; each link is therefore also cut into compact
// clusters of a few hundred samples (faces in Morton order), tested the same way. The samples of consecutive front
// faces are contiguous, so they are posed and projected a block at a time by a vectorised kernel
// (baseline, AVX2 or AVX-512 by CPUID, engine/core/isa.h; built without FMA contraction, so every
// path gives the same pixels), and only the depth test is a scalar loop. Each call uses its own
// buffers (Workspace), so envs can be sensed from many threads at once.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "engine/core/rng.h"
#include "engine/geometry/mesh.h"
#include "engine/geometry/point_cloud.h"
#include "engine/render/camera.h"

namespace reorient {

/// A mesh's surface as coloured samples in its own frame, grouped by face: face f owns samples
/// [begin[f], begin[f + 1]) and the outward normal normal[f], so a camera drops a back face's
/// samples with one test (no per-sample branch).
struct SurfaceSamples {
  std::vector<Eigen::Vector3f> position, color;      ///< per sample, face after face
  std::vector<float> x, y, z;                        ///< the positions again, as three arrays
  std::vector<Eigen::Vector3f> normal;               ///< per face (unit, outward)
  std::vector<Eigen::Vector3f> anchor;               ///< per face: a point of its plane
  std::vector<std::uint32_t> begin;                  ///< faces + 1 offsets
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();  ///< of the bounding sphere
  float radius = 0;
  /// Runs of consecutive faces with the bounding sphere of their samples, so a camera can skip
  /// the parts of a mesh that fall outside the object's rectangle or behind it. One cluster
  /// of every face unless cluster_faces() made more.
  struct Cluster {
    std::uint32_t face_begin = 0, face_end = 0;
    Eigen::Vector3f centre = Eigen::Vector3f::Zero();
    float radius = 0;
  };
  std::vector<Cluster> clusters;
  std::size_t size() const { return position.size(); }
  std::size_t faces() const { return normal.size(); }
};

/// About area / spacing^2 samples, stratified over the faces (face f gets its share of the
/// running total, so the counts sum to the total exactly and a small face may get none), each
/// at uniform barycentric coordinates with the face's colour there. Faces without area are
/// left out. Deterministic for `rng`. Throws std::invalid_argument for spacing <= 0 or a mesh
/// without area.
SurfaceSamples sample_oriented_surface(const Mesh& mesh, double spacing_m, Rng& rng);

/// Reorders the faces of `s` along a Morton curve of their samples' centres (dropping the faces
/// without samples) and groups them into clusters of about `target_samples` samples, compact
/// in space. Only for a mesh whose nearest depth per pixel is all that is read (the hand's):
/// the set of samples is unchanged, so every per-pixel minimum is too, but their order is not.
/// Throws std::invalid_argument for target_samples == 0.
void cluster_faces(SurfaceSamples* s, std::size_t target_samples);

class PointSensor {
 public:
  struct Options {
    /// Object sample spacing: well under the 2.3 mm pixel footprint of the 128 px, 42 degree
    /// rig at 0.4 m, so nearly every pixel the object covers holds a sample (the output is one
    /// point per such pixel).
    double spacing_m = 0.0012;
    /// The hand is only an occluder: its nearest depth is kept per cell of hand_cell x
    /// hand_cell pixels, and its samples need only cover the cells (a finger edge then hides
    /// at most hand_cell - 1 pixels more than it would at full resolution; hand_cell 1 with
    /// hand_spacing_m = spacing_m is the exact sensor).
    double hand_spacing_m = 0.0024;
    int hand_cell = 2;
    /// Hand links' cluster size for culling (cluster_faces); 0 keeps each link whole (the
    /// reference the clustered sensor must equal pixel for pixel).
    std::size_t cluster_samples = 256;
  };

  /// `object`: the object's mesh (canonical frame, unscaled); `links`: the hand's link meshes,
  /// each in its link frame. All cameras must share one resolution. Throws
  /// std::invalid_argument for a spacing <= 0 or hand_cell < 1.
  PointSensor(const std::vector<render::Camera>& cameras, const Mesh& object,
              const std::vector<Mesh>& links, const Options& options, std::uint64_t seed);

  /// Per-call depth buffers (one per thread).
  struct Workspace {
    std::vector<float> object_depth, hand_depth;
    std::vector<int> object_index;
    std::vector<int> cell_of_column, cell_of_row;  ///< object rectangle -> hand cells
    std::vector<int> pixel;    ///< a block of samples' pixels (-1: not in the rectangle)
    std::vector<float> depth;  ///< and their depths
  };

  /// The object points every camera sees (world frame), camera after camera, with colour.
  /// `object_pose`: object frame -> world, `scale` its uniform scale; `links`: link frame ->
  /// world, one per link mesh given at construction.
  void sense(const Eigen::Isometry3f& object_pose, float scale,
             const std::vector<Eigen::Isometry3f>& links, Workspace* ws, PointCloud* out) const;

  const std::vector<render::Camera>& cameras() const { return cameras_; }
  std::size_t object_samples() const { return object_.size(); }
  std::size_t hand_samples() const;

 private:
  std::vector<render::Camera> cameras_;
  std::vector<Eigen::Isometry3f> camera_from_world_;
  SurfaceSamples object_;
  std::vector<SurfaceSamples> links_;
  int hand_cell_ = 1;
};

}  // namespace reorient
