// Job kind `assets.sample`: one coloured point cloud of an object at an orientation, written as
// PLY with a preview picture. The jobs module registers it:
//   registry->add<AssetsSampleConfig>("assets.sample", "...", run_assets_sample);
#pragma once

#include <array>
#include <optional>
#include <string>

#include "engine/assets/objects.h"
#include "engine/core/config.h"
#include "engine/core/run_context.h"
#include "engine/geometry/ply.h"

namespace reorient {

struct AssetsSampleConfig {
  std::string object = "rubiks_cube";
  std::optional<std::string> mesh_path;
  std::optional<std::array<double, 4>> orientation;
  int seed = 0;
  int num_points = 1024;
  bool normalise = false;
  PlyFormat ply_format = PlyFormat::kBinary;
  int preview_size = 480;

  template <class V>
  void visit(V& v) {
    v("object", object, "library object to sample (ignored when mesh_path is set)",
      Rule().one_of(object_names()));
    v("mesh_path", mesh_path, "a Wavefront OBJ file to sample instead of the library object",
      Rule().non_empty().path());
    v("orientation", orientation,
      "orientation (w, x, y, z) applied to the object; null = uniformly random from the seed");
    v("seed", seed, "seed of the random orientation and of the surface sampling", Rule().ge(0));
    v("num_points", num_points, "points sampled on the surface (area-weighted)",
      Rule().ge(1).le(1'000'000));
    v("normalise", normalise, "centre on the centroid and scale into the unit sphere");
    v("ply_format", ply_format, "encoding of artifacts/cloud.ply");
    v("preview_size", preview_size, "width and height of artifacts/preview.png (pixels)",
      Rule().ge(64).le(2048));
  }
  /// Rejects a zero orientation quaternion (ConfigError at `path`.orientation).
  void validate(const std::string& path) const;
};

/// Samples the cloud, writes artifacts/cloud.ply and artifacts/preview.png, publishes the
/// preview as a snapshot ("preview", kFrame, image/png) and a summary:
/// {object, num_points, orientation_wxyz, bbox_min, bbox_max, centroid, mesh_faces,
///  surface_area_m2, mass_kg} (bbox and centroid of the written cloud). Throws RunError when
/// the mesh cannot be loaded or sampled.
void run_assets_sample(const AssetsSampleConfig& config, RunContext& ctx);

}  // namespace reorient
