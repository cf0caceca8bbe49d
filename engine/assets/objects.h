// The object library: the seven objects of the paper, generated procedurally (no downloads),
// and a loader for real YCB meshes.
//
// Every ObjectModel's mesh is expressed in the object frame: origin at the centre of its
// bounding box, metres. The colour pattern makes the orientation visible where the geometry is
// symmetric (the encoder reads colour).
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/geometry/mesh.h"

namespace reorient {

struct ObjectModel {
  std::string name;    ///< library name ("peach", ...) or the mesh file's folder name
  Mesh mesh;           ///< visual mesh, coloured; object frame, metres
  double mass_kg = 0;  ///< from the YCB object set's published masses
  Eigen::Vector3f extents = Eigen::Vector3f::Zero();  ///< nominal bounding-box size (m)
};

/// Names of the procedural objects: peach, pear, rubiks_cube, tuna_can, medium_clamp,
/// scissors, large_marker.
const std::vector<std::string>& object_names();

/// Build a procedural object. Deterministic (fixed internal seed). Throws std::invalid_argument
/// listing the valid names for an unknown name.
ObjectModel make_object(const std::string& name);

/// A cached, shared instance of make_object(name) (thread-safe).
const ObjectModel& library_object(const std::string& name);

/// Thrown for a file that cannot be parsed; the message names the file and line.
struct MeshLoadError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Load a Wavefront OBJ (as in YCB google_16k folders: textured.obj + .mtl + texture PNG).
/// Texture-mapped colours when the material and its texture load; a missing .mtl or texture is
/// a warning (written to `warnings`) and the mesh falls back to `fallback_color`. The mesh is
/// left in the file's frame and units (YCB: metres). Polygons are fan-triangulated.
ObjectModel load_obj(const std::filesystem::path& obj_path, std::vector<std::string>* warnings,
                     const Eigen::Vector3f& fallback_color = {0.7f, 0.7f, 0.7f});

}  // namespace reorient
