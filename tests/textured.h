// Shared by the tests: a copy of a mesh with a 1x1 texture on every face (uv (0, 0)).
#pragma once

#include <memory>

#include "engine/geometry/mesh.h"

namespace reorient::testing {

inline Mesh with_flat_texture(Mesh mesh, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  auto tex = std::make_shared<Texture>();
  tex->width = tex->height = 1;
  tex->rgb = {r, g, b};
  mesh.texture = tex;
  mesh.uvs = {Eigen::Vector2f(0, 0)};
  mesh.face_uvs.assign(mesh.faces.size(), Eigen::Vector3i(0, 0, 0));
  return mesh;
}

}  // namespace reorient::testing
