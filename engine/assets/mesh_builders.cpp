#include "engine/assets/mesh_builders.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "engine/core/error.h"
#include "engine/core/numbers.h"

namespace reorient::mesh_build {
namespace {

void add_quad(Mesh* m, int a, int b, int c, int d) {
  m->faces.emplace_back(a, b, c);
  m->faces.emplace_back(a, c, d);
}

}  // namespace

// --- bodies -----------------------------------------------------------------------------------

Mesh revolve(const Profile& profile, int segments, float phase) {
  const int n = static_cast<int>(profile.size());
  REORIENT_CHECK(n >= 3 && segments >= 3, "revolve: a profile of 3+ points, 3+ segments");
  REORIENT_CHECK(profile.front().x() == 0.f && profile.back().x() == 0.f,
                 "revolve: the profile must start and end on the axis");
  Mesh m;
  m.vertices.emplace_back(0.f, 0.f, profile.front().y());
  for (int i = 1; i + 1 < n; ++i) {
    REORIENT_CHECK(profile[i].x() > 0.f, "revolve: interior profile points need r > 0");
    for (int j = 0; j < segments; ++j) {
      const float t = phase + 2.f * kPiF * static_cast<float>(j) / static_cast<float>(segments);
      m.vertices.emplace_back(profile[i].x() * std::cos(t), profile[i].x() * std::sin(t),
                              profile[i].y());
    }
  }
  const int top = static_cast<int>(m.vertices.size());
  m.vertices.emplace_back(0.f, 0.f, profile.back().y());
  auto ring = [segments](int i, int j) { return 1 + (i - 1) * segments + j % segments; };
  for (int j = 0; j < segments; ++j) m.faces.emplace_back(0, ring(1, j + 1), ring(1, j));
  for (int i = 1; i + 2 < n; ++i) {
    for (int j = 0; j < segments; ++j)
      add_quad(&m, ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j));
  }
  for (int j = 0; j < segments; ++j) m.faces.emplace_back(ring(n - 2, j), ring(n - 2, j + 1), top);
  return m;
}

Mesh grid_box(const std::vector<float>& xs, const std::vector<float>& ys,
              const std::vector<float>& zs) {
  const std::vector<float>* lines[3] = {&xs, &ys, &zs};
  int count[3];
  for (int a = 0; a < 3; ++a) {
    count[a] = static_cast<int>(lines[a]->size());
    REORIENT_CHECK(count[a] >= 2, "grid_box: two or more lines per axis");
    for (int i = 1; i < count[a]; ++i)
      REORIENT_CHECK((*lines[a])[i] > (*lines[a])[i - 1], "grid_box: lines must increase");
  }
  Mesh m;
  std::vector<int> index(static_cast<std::size_t>(count[0]) * count[1] * count[2], -1);
  auto vertex = [&](const Eigen::Vector3i& g) {
    int& slot = index[(static_cast<std::size_t>(g[0]) * count[1] + g[1]) * count[2] + g[2]];
    if (slot < 0) {
      slot = static_cast<int>(m.vertices.size());
      m.vertices.emplace_back(xs[g[0]], ys[g[1]], zs[g[2]]);
    }
    return slot;
  };
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;  // e_b x e_c = e_a
    for (int side = 0; side < 2; ++side) {
      for (int u = 0; u + 1 < count[b]; ++u) {
        for (int v = 0; v + 1 < count[c]; ++v) {
          int q[4];
          const int du[4] = {0, 1, 1, 0}, dv[4] = {0, 0, 1, 1};
          for (int k = 0; k < 4; ++k) {
            Eigen::Vector3i g;
            g[a] = side == 0 ? 0 : count[a] - 1;
            g[b] = u + du[k];
            g[c] = v + dv[k];
            q[k] = vertex(g);
          }
          if (side == 1)
            add_quad(&m, q[0], q[1], q[2], q[3]);
          else
            add_quad(&m, q[0], q[3], q[2], q[1]);
        }
      }
    }
  }
  return m;
}

Mesh box(const Eigen::Vector3f& size) {
  const Eigen::Vector3f h = size / 2.f;
  return grid_box({-h.x(), h.x()}, {-h.y(), h.y()}, {-h.z(), h.z()});
}

void round_box_edges(Mesh* mesh, const Eigen::Vector3f& half, float radius) {
  const Eigen::Vector3f inner = half - Eigen::Vector3f::Constant(radius);
  REORIENT_CHECK(radius > 0.f && inner.minCoeff() >= 0.f, "round_box_edges: bad radius");
  for (Eigen::Vector3f& v : mesh->vertices) {
    const Eigen::Vector3f q = v.cwiseMax(-inner).cwiseMin(inner);
    const Eigen::Vector3f d = v - q;
    const float len = d.norm();
    if (len > 0.f) v = q + d * (radius / len);
  }
}

Mesh rounded_box(const Eigen::Vector3f& size, float radius, int steps) {
  if (radius <= 0.f) return box(size);
  REORIENT_CHECK(steps >= 1, "rounded_box: steps >= 1");
  const Eigen::Vector3f half = size / 2.f;
  std::vector<float> lines[3];
  for (int a = 0; a < 3; ++a) {
    const float inner = half[a] - radius;
    REORIENT_CHECK(inner >= 0.f, "rounded_box: radius larger than half the size");
    // Band lines at tan-spaced offsets project to equal angles on the rounded edge.
    std::vector<float> band;
    for (int s = steps; s >= 1; --s)
      band.push_back(radius * std::tan(0.25f * kPiF * static_cast<float>(s) / steps));
    for (float b : band) lines[a].push_back(-inner - b);
    if (inner > 0.f) lines[a].push_back(-inner);  // at inner == 0 the two lines coincide
    lines[a].push_back(inner);
    for (auto it = band.rbegin(); it != band.rend(); ++it) lines[a].push_back(inner + *it);
  }
  Mesh m = grid_box(lines[0], lines[1], lines[2]);
  round_box_edges(&m, half, radius);
  return m;
}

Mesh cylinder(float radius, float z0, float z1, int segments) {
  return revolve({{0.f, z0}, {radius, z0}, {radius, z1}, {0.f, z1}}, segments);
}

Mesh ellipsoid(const Eigen::Vector3f& radii, int rings, int segments) {
  REORIENT_CHECK(rings >= 2, "ellipsoid: rings >= 2");
  Profile p;
  for (int i = 0; i <= rings; ++i) {
    const float t = kPiF * static_cast<float>(i) / static_cast<float>(rings);
    p.emplace_back(i == 0 || i == rings ? 0.f : std::sin(t), -std::cos(t));
  }
  Mesh m = revolve(p, segments);
  for (Eigen::Vector3f& v : m.vertices) v = v.cwiseProduct(radii);
  return m;
}

Mesh capsule(float radius, float z0, float z1, int rings, int segments) {
  REORIENT_CHECK(rings >= 1 && z1 >= z0, "capsule: rings >= 1 and z1 >= z0");
  Profile p{{0.f, z0 - radius}};
  for (int i = 1; i <= rings; ++i) {
    const float t = 0.5f * kPiF * static_cast<float>(i) / static_cast<float>(rings);
    p.emplace_back(radius * std::sin(t), z0 - radius * std::cos(t));
  }
  for (int i = z1 > z0 ? 0 : 1; i < rings; ++i) {
    const float t = 0.5f * kPiF * static_cast<float>(i) / static_cast<float>(rings);
    p.emplace_back(radius * std::cos(t), z1 + radius * std::sin(t));
  }
  p.emplace_back(0.f, z1 + radius);
  return revolve(p, segments);
}

// --- placement and colour ---------------------------------------------------------------------

void deform(Mesh* mesh, const std::function<Eigen::Vector3f(const Eigen::Vector3f&)>& f) {
  for (Eigen::Vector3f& v : mesh->vertices) v = f(v);
}

void centre_on_bbox(Mesh* mesh) {
  const Eigen::Vector3f c = bounding_box(*mesh).center();
  for (Eigen::Vector3f& v : mesh->vertices) v -= c;
}

Eigen::Matrix3f frame(const Eigen::Vector3f& x_to, const Eigen::Vector3f& y_to) {
  Eigen::Matrix3f r;
  r.col(0) = x_to;
  r.col(1) = y_to;
  r.col(2) = x_to.cross(y_to);
  return r;
}

void paint_faces(Mesh* mesh, const FacePaint& paint) {
  mesh->vertex_colors.clear();
  mesh->face_colors.resize(mesh->faces.size());
  for (std::size_t f = 0; f < mesh->faces.size(); ++f) {
    const Eigen::Vector3f& a = mesh->vertices[mesh->faces[f][0]];
    const Eigen::Vector3f& b = mesh->vertices[mesh->faces[f][1]];
    const Eigen::Vector3f& c = mesh->vertices[mesh->faces[f][2]];
    Eigen::Vector3f n = (b - a).cross(c - a);
    n = n.norm() > 0.f ? Eigen::Vector3f(n.normalized()) : Eigen::Vector3f::UnitZ();
    mesh->face_colors[f] = paint((a + b + c) / 3.f, n);
  }
}

void paint_vertices(Mesh* mesh,
                    const std::function<Eigen::Vector3f(const Eigen::Vector3f&)>& paint) {
  mesh->face_colors.clear();
  mesh->vertex_colors.resize(mesh->vertices.size());
  for (std::size_t v = 0; v < mesh->vertices.size(); ++v)
    mesh->vertex_colors[v] = paint(mesh->vertices[v]);
}

std::shared_ptr<const Texture> paint_texture(
    int width, int height, const std::function<Eigen::Vector3f(const Eigen::Vector2f&)>& paint) {
  REORIENT_CHECK(width > 0 && height > 0, "paint_texture: empty size");
  auto tex = std::make_shared<Texture>();
  tex->width = width;
  tex->height = height;
  tex->rgb.resize(static_cast<std::size_t>(width) * height * 3);
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      // Pixel centres; row 0 is the top of the image, i.e. v = 1.
      const float u = (static_cast<float>(col) + 0.5f) / static_cast<float>(width);
      const float v = 1.f - (static_cast<float>(row) + 0.5f) / static_cast<float>(height);
      const Eigen::Vector3f c = paint(Eigen::Vector2f(u, v));
      std::uint8_t* px = tex->rgb.data() + (static_cast<std::size_t>(row) * width + col) * 3;
      for (int k = 0; k < 3; ++k)
        px[k] = static_cast<std::uint8_t>(std::lround(255.f * std::clamp(c[k], 0.f, 1.f)));
    }
  }
  return tex;
}

void planar_uvs(Mesh* mesh, const Eigen::AlignedBox2f& region, const Eigen::AlignedBox2f& uv_box,
                std::shared_ptr<const Texture> texture) {
  REORIENT_CHECK(!region.isEmpty() && texture, "planar_uvs: empty region or no texture");
  const Eigen::Vector2f scale = uv_box.sizes().cwiseQuotient(region.sizes());
  mesh->uvs.clear();
  for (const Eigen::Vector3f& v : mesh->vertices) {
    REORIENT_CHECK(region.contains(v.head<2>()), "planar_uvs: a vertex outside the region");
    mesh->uvs.push_back(uv_box.min() + (v.head<2>() - region.min()).cwiseProduct(scale));
  }
  mesh->face_uvs = mesh->faces;
  mesh->texture = std::move(texture);
  mesh->vertex_colors.clear();
  mesh->face_colors.clear();
}

Eigen::Vector3f mix(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float t) {
  t = std::clamp(t, 0.f, 1.f);
  return (1.f - t) * a + t * b;
}

float smoothstep(float e0, float e1, float x) {
  const float t = std::clamp((x - e0) / (e1 - e0), 0.f, 1.f);
  return t * t * (3.f - 2.f * t);
}

Eigen::Vector3f rgb255(int r, int g, int b) {
  return Eigen::Vector3f(static_cast<float>(r), static_cast<float>(g), static_cast<float>(b)) /
         255.f;
}

}  // namespace reorient::mesh_build
