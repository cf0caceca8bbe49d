// The seven procedural objects, one builder each (internal to engine/assets; the public entry
// points are object_names / make_object / library_object in objects.h).
//
// Builders model in millimetres and hand the mesh to finish_object(), which converts to metres
// and puts the origin at the bounding-box centre.
#pragma once

#include <string>

#include "engine/assets/objects.h"

namespace reorient::procedural {

/// Scales a millimetre mesh to metres, centres its bounding box on the origin and checks it.
/// `extents_mm` is the nominal bounding-box size.
ObjectModel finish_object(std::string name, Mesh mesh_mm, double mass_kg,
                          const Eigen::Vector3f& extents_mm);

ObjectModel peach();         ///< procedural_fruit.cpp
ObjectModel pear();          ///< procedural_fruit.cpp
ObjectModel rubiks_cube();   ///< procedural.cpp
ObjectModel tuna_can();      ///< procedural.cpp
ObjectModel large_marker();  ///< procedural.cpp
ObjectModel medium_clamp();  ///< procedural_tools.cpp
ObjectModel scissors();      ///< procedural_tools.cpp

}  // namespace reorient::procedural
