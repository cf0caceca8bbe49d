#include "engine/geometry/mesh.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <numeric>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <utility>

namespace reorient {
namespace {

int wrap_index(long i, int n) {
  const long m = i % n;
  return static_cast<int>(m < 0 ? m + n : m);
}

float wrap_unit(float t) {
  if (!std::isfinite(t)) return 0.f;
  return t - std::floor(t);
}

bool textured(const Mesh& mesh, std::size_t f) {
  return mesh.texture && !mesh.face_uvs.empty() && mesh.face_uvs[f].minCoeff() >= 0;
}

std::string face_name(std::size_t f) { return "face " + std::to_string(f); }

}  // namespace

Eigen::Vector3f Texture::sample(float u, float v) const {
  if (width <= 0 || height <= 0 ||
      rgb.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3) {
    throw std::invalid_argument("Texture::sample: texture is empty or its size does not match " +
                                std::to_string(width) + "x" + std::to_string(height));
  }
  // Pixel centres sit at half-integers; row 0 is the top, so v = 1 is the top edge.
  const double x = static_cast<double>(wrap_unit(u)) * width - 0.5;
  const double y = (1.0 - static_cast<double>(wrap_unit(v))) * height - 0.5;
  const double x0 = std::floor(x);
  const double y0 = std::floor(y);
  const float fx = static_cast<float>(x - x0);
  const float fy = static_cast<float>(y - y0);
  const int xa = wrap_index(static_cast<long>(x0), width);
  const int xb = wrap_index(static_cast<long>(x0) + 1, width);
  const int ya = wrap_index(static_cast<long>(y0), height);
  const int yb = wrap_index(static_cast<long>(y0) + 1, height);
  auto texel = [&](int px, int py) {
    const std::uint8_t* p = rgb.data() + (static_cast<std::size_t>(py) * width + px) * 3;
    return Eigen::Vector3f(p[0], p[1], p[2]);
  };
  const Eigen::Vector3f top = (1.f - fx) * texel(xa, ya) + fx * texel(xb, ya);
  const Eigen::Vector3f bottom = (1.f - fx) * texel(xa, yb) + fx * texel(xb, yb);
  return ((1.f - fy) * top + fy * bottom) / 255.f;
}

void Mesh::check() const {
  const auto nv = static_cast<long>(vertices.size());
  for (std::size_t f = 0; f < faces.size(); ++f) {
    for (int c = 0; c < 3; ++c) {
      if (faces[f][c] < 0 || faces[f][c] >= nv) {
        throw std::invalid_argument("Mesh: " + face_name(f) + " uses vertex " +
                                    std::to_string(faces[f][c]) + ", but there are " +
                                    std::to_string(nv) + " vertices");
      }
    }
  }
  if (!vertex_colors.empty() && vertex_colors.size() != vertices.size()) {
    throw std::invalid_argument("Mesh: " + std::to_string(vertex_colors.size()) +
                                " vertex colours for " + std::to_string(vertices.size()) +
                                " vertices");
  }
  if (!face_colors.empty() && face_colors.size() != faces.size()) {
    throw std::invalid_argument("Mesh: " + std::to_string(face_colors.size()) +
                                " face colours for " + std::to_string(faces.size()) + " faces");
  }
  if (!face_uvs.empty() && face_uvs.size() != faces.size()) {
    throw std::invalid_argument("Mesh: " + std::to_string(face_uvs.size()) +
                                " face uv triples for " + std::to_string(faces.size()) + " faces");
  }
  const auto nuv = static_cast<long>(uvs.size());
  for (std::size_t f = 0; f < face_uvs.size(); ++f) {
    const Eigen::Vector3i& t = face_uvs[f];
    if (t == Eigen::Vector3i::Constant(-1)) continue;
    for (int c = 0; c < 3; ++c) {
      if (t[c] < 0 || t[c] >= nuv) {
        throw std::invalid_argument("Mesh: " + face_name(f) + " uses uv " +
                                    std::to_string(t[c]) + ", but there are " +
                                    std::to_string(nuv) + " uvs");
      }
    }
  }
  if (texture) {
    if (face_uvs.empty()) throw std::invalid_argument("Mesh: a texture but no face uvs");
    if (texture->width <= 0 || texture->height <= 0 ||
        texture->rgb.size() != static_cast<std::size_t>(texture->width) * texture->height * 3) {
      throw std::invalid_argument("Mesh: texture of " + std::to_string(texture->width) + "x" +
                                  std::to_string(texture->height) + " holds " +
                                  std::to_string(texture->rgb.size()) + " bytes");
    }
  }
}

Eigen::Vector3f color_at(const Mesh& mesh, std::size_t f, float b1, float b2) {
  if (f >= mesh.faces.size()) {
    throw std::invalid_argument("color_at: " + face_name(f) + " of " +
                                std::to_string(mesh.faces.size()));
  }
  const float b0 = 1.f - b1 - b2;
  if (textured(mesh, f)) {
    const Eigen::Vector3i& t = mesh.face_uvs[f];
    const Eigen::Vector2f uv = b0 * mesh.uvs[t[0]] + b1 * mesh.uvs[t[1]] + b2 * mesh.uvs[t[2]];
    return mesh.texture->sample(uv.x(), uv.y());
  }
  if (!mesh.vertex_colors.empty()) {
    const Eigen::Vector3i& v = mesh.faces[f];
    return b0 * mesh.vertex_colors[v[0]] + b1 * mesh.vertex_colors[v[1]] +
           b2 * mesh.vertex_colors[v[2]];
  }
  if (!mesh.face_colors.empty()) return mesh.face_colors[f];
  return mesh.default_color;
}

std::vector<Eigen::Vector3f> per_vertex_colors(const Mesh& mesh) {
  if (!mesh.vertex_colors.empty()) return mesh.vertex_colors;
  std::vector<Eigen::Vector3f> sum(mesh.vertices.size(), Eigen::Vector3f::Zero());
  std::vector<int> count(mesh.vertices.size(), 0);
  static const float kCorner[3][2] = {{0.f, 0.f}, {1.f, 0.f}, {0.f, 1.f}};
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.faces[f][c];
      sum[v] += color_at(mesh, f, kCorner[c][0], kCorner[c][1]);
      ++count[v];
    }
  }
  for (std::size_t v = 0; v < sum.size(); ++v) {
    sum[v] = count[v] > 0 ? Eigen::Vector3f(sum[v] / static_cast<float>(count[v]))
                          : mesh.default_color;
  }
  return sum;
}

void append(Mesh* a, const Mesh& b) {
  a->check();
  b.check();
  if (a->vertices.empty() && a->faces.empty()) {
    *a = b;
    return;
  }
  if (b.vertices.empty() && b.faces.empty()) return;
  if (a->texture && b.texture && a->texture != b.texture) {
    throw std::invalid_argument("append: both meshes carry a texture (at most one is allowed)");
  }
  const std::size_t va = a->vertices.size();
  const std::size_t fa = a->faces.size();
  const std::size_t uva = a->uvs.size();

  // Colour channels. Vertex colours outrank face colours, so a side without them gets the
  // colours its faces would have given (per_vertex_colors); face colours are filled with the
  // side's default colour, which is also how differing defaults are kept.
  const bool need_vc = !a->vertex_colors.empty() || !b.vertex_colors.empty();
  const bool need_fc = !a->face_colors.empty() || !b.face_colors.empty() ||
                       a->default_color != b.default_color;
  if (need_vc) {
    std::vector<Eigen::Vector3f> ca = per_vertex_colors(*a);
    std::vector<Eigen::Vector3f> cb = per_vertex_colors(b);
    ca.insert(ca.end(), cb.begin(), cb.end());
    a->vertex_colors = std::move(ca);
  }
  if (need_fc) {
    if (a->face_colors.empty()) a->face_colors.assign(fa, a->default_color);
    if (b.face_colors.empty()) {
      a->face_colors.insert(a->face_colors.end(), b.faces.size(), b.default_color);
    } else {
      a->face_colors.insert(a->face_colors.end(), b.face_colors.begin(), b.face_colors.end());
    }
  }
  // Texture coordinates: faces of an untextured side are marked (-1, -1, -1).
  const bool a_tex = a->texture != nullptr;
  const bool b_tex = b.texture != nullptr;
  if (a_tex || b_tex) {
    if (!a_tex) a->face_uvs.assign(fa, Eigen::Vector3i::Constant(-1));
    if (b_tex) {
      a->uvs.insert(a->uvs.end(), b.uvs.begin(), b.uvs.end());
      for (const Eigen::Vector3i& t : b.face_uvs) {
        a->face_uvs.push_back(t.minCoeff() < 0 ? t : Eigen::Vector3i(t.array() + int(uva)));
      }
      a->texture = b.texture;
    } else {
      a->face_uvs.insert(a->face_uvs.end(), b.faces.size(), Eigen::Vector3i::Constant(-1));
    }
  } else {
    a->face_uvs.clear();
    a->uvs.clear();
  }
  a->vertices.insert(a->vertices.end(), b.vertices.begin(), b.vertices.end());
  for (const Eigen::Vector3i& f : b.faces) a->faces.push_back(f.array() + int(va));
}

void transform(Mesh* mesh, const Eigen::Matrix3f& R, const Eigen::Vector3f& t) {
  for (Eigen::Vector3f& v : mesh->vertices) v = R * v + t;
}

double surface_area(const Mesh& mesh) {
  double area = 0.0;
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3d a = mesh.vertices[f[0]].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[f[1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[f[2]].cast<double>();
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  return area;
}

double volume(const Mesh& mesh) {
  double six_v = 0.0;
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3d a = mesh.vertices[f[0]].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[f[1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[f[2]].cast<double>();
    six_v += a.dot(b.cross(c));
  }
  return six_v / 6.0;
}

Eigen::Vector3d solid_centroid(const Mesh& mesh) {
  // Tetrahedra from a reference point near the mesh, for precision far from the origin.
  const Eigen::Vector3d ref = bounding_box(mesh).center().cast<double>();
  double six_v = 0.0;
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3d a = mesh.vertices[f[0]].cast<double>() - ref;
    const Eigen::Vector3d b = mesh.vertices[f[1]].cast<double>() - ref;
    const Eigen::Vector3d c = mesh.vertices[f[2]].cast<double>() - ref;
    const double w = a.dot(b.cross(c));
    six_v += w;
    moment += w * (a + b + c) / 4.0;
  }
  if (!(std::abs(six_v) > 0.0)) {
    throw std::invalid_argument("solid_centroid: the mesh encloses no volume");
  }
  return ref + moment / six_v;
}

Eigen::AlignedBox3f bounding_box(const Mesh& mesh) {
  Eigen::AlignedBox3f box;  // empty
  for (const Eigen::Vector3f& v : mesh.vertices) box.extend(v);
  return box;
}

namespace {

struct CellHash {
  std::size_t operator()(const std::array<long long, 3>& k) const {
    std::size_t h = 0;
    for (long long c : k) h = h * 0x9e3779b97f4a7c15ULL + static_cast<std::size_t>(c);
    return h;
  }
};

int find_root(std::vector<int>* parent, int i) {
  while ((*parent)[i] != i) {
    (*parent)[i] = (*parent)[(*parent)[i]];
    i = (*parent)[i];
  }
  return i;
}

// For each vertex, a representative of its cluster of vertices within `tol` (union-find over
// a spatial hash of cell `tol`; tol <= 0 welds only identical positions).
std::vector<int> weld(const std::vector<Eigen::Vector3f>& vertices, float tol) {
  const int n = static_cast<int>(vertices.size());
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  std::unordered_map<std::array<long long, 3>, std::vector<int>, CellHash> grid;
  auto key_of = [&](const Eigen::Vector3f& p) {
    std::array<long long, 3> k{};
    for (int c = 0; c < 3; ++c) {
      if (tol > 0.f) {
        k[c] = static_cast<long long>(std::floor(static_cast<double>(p[c]) / tol));
      } else {
        const float v = p[c] == 0.f ? 0.f : p[c];  // -0 and +0 weld
        std::int32_t bits;
        std::memcpy(&bits, &v, sizeof bits);
        k[c] = bits;
      }
    }
    return k;
  };
  for (int i = 0; i < n; ++i) {
    const std::array<long long, 3> k = key_of(vertices[i]);
    const int reach = tol > 0.f ? 1 : 0;
    for (int dx = -reach; dx <= reach; ++dx) {
      for (int dy = -reach; dy <= reach; ++dy) {
        for (int dz = -reach; dz <= reach; ++dz) {
          auto it = grid.find({k[0] + dx, k[1] + dy, k[2] + dz});
          if (it == grid.end()) continue;
          for (int j : it->second) {
            if ((vertices[i] - vertices[j]).norm() <= std::max(tol, 0.f)) {
              parent[find_root(&parent, i)] = find_root(&parent, j);
            }
          }
        }
      }
    }
    grid[k].push_back(i);
  }
  for (int i = 0; i < n; ++i) parent[i] = find_root(&parent, i);
  return parent;
}

}  // namespace

EdgeReport edge_report(const Mesh& mesh, float weld_tolerance) {
  mesh.check();
  const std::vector<int> rep = weld(mesh.vertices, weld_tolerance);
  std::vector<std::pair<int, int>> edges;
  edges.reserve(mesh.faces.size() * 3);
  for (const Eigen::Vector3i& f : mesh.faces) {
    for (int c = 0; c < 3; ++c) {
      const int a = rep[f[c]];
      const int b = rep[f[(c + 1) % 3]];
      if (a != b) edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(edges.begin(), edges.end());
  EdgeReport report;
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    ++report.edges;
    if (j - i == 1) ++report.boundary;
    if (j - i > 2) ++report.non_manifold;
    i = j;
  }
  return report;
}

PointCloud sample_surface(const Mesh& mesh, std::size_t n, Rng& rng) {
  mesh.check();
  std::vector<double> cumulative(mesh.faces.size());
  double total = 0.0;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const Eigen::Vector3d a = mesh.vertices[mesh.faces[f][0]].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[mesh.faces[f][1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[mesh.faces[f][2]].cast<double>();
    total += 0.5 * (b - a).cross(c - a).norm();
    cumulative[f] = total;
  }
  if (!(total > 0.0) || !std::isfinite(total)) {
    throw std::invalid_argument("sample_surface: the mesh has zero (or non-finite) area");
  }
  PointCloud out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double r = rng.uniform() * total;
    auto it = std::upper_bound(cumulative.begin(), cumulative.end(), r);
    // r can round up to `total`: take the first face that reaches it (never a zero-area one).
    if (it == cumulative.end()) it = std::lower_bound(cumulative.begin(), cumulative.end(), total);
    const auto f = static_cast<std::size_t>(it - cumulative.begin());
    const double s = std::sqrt(rng.uniform());
    const double r2 = rng.uniform();
    const float b1 = static_cast<float>(s * (1.0 - r2));
    const float b2 = static_cast<float>(s * r2);
    const float b0 = static_cast<float>(1.0 - s);
    const Eigen::Vector3i& tri = mesh.faces[f];
    out.xyz(i) = b0 * mesh.vertices[tri[0]] + b1 * mesh.vertices[tri[1]] +
                 b2 * mesh.vertices[tri[2]];
    out.rgb(i) = color_at(mesh, f, b1, b2);
  }
  return out;
}

}  // namespace reorient
