#include "engine/geometry/mesh_simplify.h"

#include <algorithm>
#include <cstdint>
#include <queue>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace reorient {
namespace {

using Quadric = Eigen::Matrix4d;

std::uint64_t edge_key(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
}

struct Candidate {
  double cost;
  int from, to;
  unsigned from_stamp, to_stamp;
  bool operator>(const Candidate& o) const { return cost > o.cost; }
};

class Simplifier {
 public:
  Simplifier(const Mesh& mesh, const SimplifyOptions& options)
      : mesh_(mesh), options_(options) {
    const std::size_t nv = mesh.vertices.size();
    pos_.resize(nv);
    for (std::size_t i = 0; i < nv; ++i) pos_[i] = mesh.vertices[i].cast<double>();
    faces_ = mesh.faces;
    face_alive_.assign(faces_.size(), 1);
    vertex_alive_.assign(nv, 1);
    locked_.assign(nv, 0);
    stamp_.assign(nv, 0);
    quadric_.assign(nv, Quadric::Zero());
    vertex_faces_.resize(nv);
    for (std::size_t f = 0; f < faces_.size(); ++f) {
      const Eigen::Vector3i& t = faces_[f];
      for (int c = 0; c < 3; ++c) vertex_faces_[t[c]].push_back(static_cast<int>(f));
      const Eigen::Vector3d n = (pos_[t[1]] - pos_[t[0]]).cross(pos_[t[2]] - pos_[t[0]]);
      if (n.norm() < 1e-20) continue;  // a degenerate face has no plane
      Eigen::Vector4d plane;
      plane << n.normalized(), 0;
      plane[3] = -plane.head<3>().dot(pos_[t[0]]);
      const Quadric k = plane * plane.transpose();
      for (int c = 0; c < 3; ++c) quadric_[t[c]] += k;
    }
    // Edges: open, non-manifold and colour-region edges lock their vertices.
    struct EdgeUse {
      int count = 0;
      int first_face = -1;
      bool colour_break = false;
    };
    std::unordered_map<std::uint64_t, EdgeUse> edges;
    edges.reserve(faces_.size() * 2);
    for (std::size_t f = 0; f < faces_.size(); ++f) {
      for (int c = 0; c < 3; ++c) {
        EdgeUse& e = edges[edge_key(faces_[f][c], faces_[f][(c + 1) % 3])];
        ++e.count;
        if (e.first_face < 0) e.first_face = static_cast<int>(f);
        else if (!mesh.face_colors.empty() &&
                 mesh.face_colors[f] != mesh.face_colors[e.first_face])
          e.colour_break = true;
      }
    }
    for (const auto& [key, e] : edges) {
      const int a = static_cast<int>(key >> 32), b = static_cast<int>(key & 0xffffffffu);
      const bool colour_step =
          !mesh.vertex_colors.empty() &&
          (mesh.vertex_colors[a] - mesh.vertex_colors[b]).norm() > options.max_color_step;
      if (e.count == 2 && !e.colour_break && !colour_step) continue;
      locked_[a] = 1;
      locked_[b] = 1;
    }
    for (const auto& [key, e] : edges) {
      if (e.count != 2) continue;
      push(static_cast<int>(key >> 32), static_cast<int>(key & 0xffffffffu));
      push(static_cast<int>(key & 0xffffffffu), static_cast<int>(key >> 32));
    }
  }

  void run() {
    const double limit = options_.max_error * options_.max_error;
    while (!heap_.empty()) {
      const Candidate c = heap_.top();
      heap_.pop();
      if (c.cost > limit) break;
      if (!vertex_alive_[c.from] || !vertex_alive_[c.to] || stamp_[c.from] != c.from_stamp ||
          stamp_[c.to] != c.to_stamp)
        continue;
      collapse(c.from, c.to);
    }
  }

  Mesh result() const {
    Mesh out;
    std::vector<int> index(pos_.size(), -1);
    for (std::size_t i = 0; i < pos_.size(); ++i) {
      if (!vertex_alive_[i] || vertex_faces_[i].empty()) continue;
      index[i] = static_cast<int>(out.vertices.size());
      out.vertices.push_back(mesh_.vertices[i]);
      if (!mesh_.vertex_colors.empty()) out.vertex_colors.push_back(mesh_.vertex_colors[i]);
    }
    for (std::size_t f = 0; f < faces_.size(); ++f) {
      if (!face_alive_[f]) continue;
      const Eigen::Vector3i& t = faces_[f];
      out.faces.emplace_back(index[t[0]], index[t[1]], index[t[2]]);
      if (!mesh_.face_colors.empty()) out.face_colors.push_back(mesh_.face_colors[f]);
    }
    out.default_color = mesh_.default_color;
    return out;
  }

 private:
  double cost(int from, int to) const {
    Eigen::Vector4d p;
    p << pos_[to], 1;
    return std::max(0.0, p.dot((quadric_[from] + quadric_[to]) * p));
  }
  void push(int from, int to) {
    if (locked_[from]) return;
    heap_.push({cost(from, to), from, to, stamp_[from], stamp_[to]});
  }
  std::vector<int> neighbours(int v) const {
    std::vector<int> out;
    for (int f : vertex_faces_[v])
      for (int c = 0; c < 3; ++c)
        if (faces_[f][c] != v) out.push_back(faces_[f][c]);
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
  }

  // Moves `from` onto `to` when the result stays manifold, unfolded and colour-faithful.
  void collapse(int from, int to) {
    std::vector<int> shared, moved;
    std::vector<int> opposite;
    for (int f : vertex_faces_[from]) {
      const Eigen::Vector3i& t = faces_[f];
      if (t[0] == to || t[1] == to || t[2] == to) {
        shared.push_back(f);
        for (int c = 0; c < 3; ++c)
          if (t[c] != to && t[c] != from) opposite.push_back(t[c]);
      } else {
        moved.push_back(f);
      }
    }
    if (shared.empty()) return;
    // Link condition: the two vertices may share no neighbour but the shared faces' corners.
    const std::vector<int> a = neighbours(from), b = neighbours(to);
    std::vector<int> common;
    std::set_intersection(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(common));
    std::sort(opposite.begin(), opposite.end());
    opposite.erase(std::unique(opposite.begin(), opposite.end()), opposite.end());
    if (common != opposite) return;
    if (!mesh_.vertex_colors.empty() &&
        (mesh_.vertex_colors[from] - mesh_.vertex_colors[to]).norm() > options_.max_color_step)
      return;
    for (int f : moved) {
      const Eigen::Vector3i& t = faces_[f];
      Eigen::Vector3d p[3], q[3];
      for (int c = 0; c < 3; ++c) {
        p[c] = pos_[t[c]];
        q[c] = t[c] == from ? pos_[to] : p[c];
      }
      const Eigen::Vector3d n0 = (p[1] - p[0]).cross(p[2] - p[0]);
      const Eigen::Vector3d n1 = (q[1] - q[0]).cross(q[2] - q[0]);
      const double l0 = n0.norm(), l1 = n1.norm();
      if (l1 < 1e-20) return;
      if (l0 > 1e-20 && n0.dot(n1) < options_.min_normal_cos * l0 * l1) return;
    }
    for (int f : shared) {
      face_alive_[f] = 0;
      for (int c = 0; c < 3; ++c) {
        const int w = faces_[f][c];
        if (w == from) continue;
        auto& list = vertex_faces_[w];
        list.erase(std::find(list.begin(), list.end(), f));
      }
    }
    for (int f : moved) {
      for (int c = 0; c < 3; ++c)
        if (faces_[f][c] == from) faces_[f][c] = to;
      vertex_faces_[to].push_back(f);
    }
    vertex_faces_[from].clear();
    vertex_alive_[from] = 0;
    quadric_[to] += quadric_[from];
    ++stamp_[to];
    for (int w : neighbours(to)) {
      push(to, w);
      push(w, to);
    }
  }

  const Mesh& mesh_;
  const SimplifyOptions& options_;
  std::vector<Eigen::Vector3d> pos_;
  std::vector<Eigen::Vector3i> faces_;
  std::vector<char> face_alive_, vertex_alive_, locked_;
  std::vector<unsigned> stamp_;
  std::vector<Quadric, Eigen::aligned_allocator<Quadric>> quadric_;
  std::vector<std::vector<int>> vertex_faces_;
  std::priority_queue<Candidate, std::vector<Candidate>, std::greater<Candidate>> heap_;
};

}  // namespace

Mesh simplify(const Mesh& mesh, const SimplifyOptions& options, SimplifyReport* report) {
  mesh.check();
  if (!(options.max_error > 0))
    throw std::invalid_argument("simplify: max_error must be > 0 (metres), got " +
                                std::to_string(options.max_error));
  if (!(options.min_normal_cos > -1 && options.min_normal_cos < 1))
    throw std::invalid_argument("simplify: min_normal_cos must be in (-1, 1), got " +
                                std::to_string(options.min_normal_cos));
  if (!(options.max_color_step >= 0))
    throw std::invalid_argument("simplify: max_color_step must be >= 0, got " +
                                std::to_string(options.max_color_step));
  SimplifyReport r;
  r.faces_before = mesh.faces.size();
  r.vertices_before = mesh.vertices.size();
  r.textured = mesh.texture && !mesh.face_uvs.empty();
  Mesh out;
  if (r.textured) {
    out = mesh;
  } else {
    Simplifier s(mesh, options);
    s.run();
    out = s.result();
  }
  r.faces_after = out.faces.size();
  r.vertices_after = out.vertices.size();
  if (report) *report = r;
  return out;
}

}  // namespace reorient
