// Planar polygons of mesh_builders.h: ear-clipping triangulation with holes and prisms.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "engine/assets/mesh_builders.h"
#include "engine/core/error.h"
#include "engine/core/numbers.h"

namespace reorient::mesh_build {
namespace {

using Vec2d = Eigen::Vector2d;

void add_quad(Mesh* m, int a, int b, int c, int d) {
  m->faces.emplace_back(a, b, c);
  m->faces.emplace_back(a, c, d);
}

double orient(const Vec2d& a, const Vec2d& b, const Vec2d& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

bool on_segment(const Vec2d& a, const Vec2d& b, const Vec2d& p) {
  return std::min(a.x(), b.x()) <= p.x() && p.x() <= std::max(a.x(), b.x()) &&
         std::min(a.y(), b.y()) <= p.y() && p.y() <= std::max(a.y(), b.y());
}

// Whether the closed segments p1p2 and q1q2 share a point.
bool segments_touch(const Vec2d& p1, const Vec2d& p2, const Vec2d& q1, const Vec2d& q2) {
  const double d1 = orient(q1, q2, p1), d2 = orient(q1, q2, p2);
  const double d3 = orient(p1, p2, q1), d4 = orient(p1, p2, q2);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0)))
    return true;
  return (d1 == 0 && on_segment(q1, q2, p1)) || (d2 == 0 && on_segment(q1, q2, p2)) ||
         (d3 == 0 && on_segment(p1, p2, q1)) || (d4 == 0 && on_segment(p1, p2, q2));
}

// Ear clipping over a counter-clockwise, weakly simple index polygon (bridges may repeat
// points). Points at the same position as a candidate ear's corners never block it.
class EarClipper {
 public:
  EarClipper(const std::vector<Vec2d>& pts, double eps) : pts_(pts), eps_(eps) {}

  std::vector<Eigen::Vector3i> run(const std::vector<int>& poly) {
    poly_ = poly;
    const int n = static_cast<int>(poly_.size());
    prev_.resize(n);
    next_.resize(n);
    for (int i = 0; i < n; ++i) {
      prev_[i] = (i + n - 1) % n;
      next_[i] = (i + 1) % n;
    }
    std::vector<Eigen::Vector3i> tris;
    int remaining = n, cur = 0, misses = 0;
    while (remaining > 3) {
      if (is_ear(cur)) {
        cur = clip(cur, &tris);
        --remaining;
        misses = 0;
        continue;
      }
      cur = next_[cur];
      if (++misses > remaining) {  // no clean ear (numerical corner case): take the most convex
        int best = cur;
        double best_turn = -std::numeric_limits<double>::infinity();
        for (int k = 0, i = cur; k < remaining; ++k, i = next_[i]) {
          if (turn(i) > best_turn) best_turn = turn(i), best = i;
        }
        cur = clip(best, &tris);
        --remaining;
        misses = 0;
      }
    }
    tris.emplace_back(poly_[prev_[cur]], poly_[cur], poly_[next_[cur]]);
    return tris;
  }

 private:
  const Vec2d& at(int node) const { return pts_[poly_[node]]; }
  double turn(int i) const { return orient(at(prev_[i]), at(i), at(next_[i])); }

  int clip(int i, std::vector<Eigen::Vector3i>* tris) {
    tris->emplace_back(poly_[prev_[i]], poly_[i], poly_[next_[i]]);
    next_[prev_[i]] = next_[i];
    prev_[next_[i]] = prev_[i];
    return next_[i];
  }

  bool is_ear(int i) const {
    if (turn(i) <= eps_) return false;
    const Vec2d &a = at(prev_[i]), &b = at(i), &c = at(next_[i]);
    for (int k = next_[next_[i]]; k != prev_[i]; k = next_[k]) {
      const Vec2d& q = at(k);
      if (q == a || q == b || q == c) continue;
      if (orient(a, b, q) >= 0 && orient(b, c, q) >= 0 && orient(c, a, q) >= 0) return false;
    }
    return true;
  }

  const std::vector<Vec2d>& pts_;
  double eps_;
  std::vector<int> poly_, prev_, next_;
};

// Whether b lies inside the interior angle of the counter-clockwise polygon at node a.
bool in_cone(const Vec2d& a0, const Vec2d& a, const Vec2d& a1, const Vec2d& b) {
  if (orient(a, a1, a0) >= 0) return orient(a, b, a0) > 0 && orient(b, a, a1) > 0;
  return !(orient(a, b, a1) >= 0 && orient(b, a, a0) >= 0);
}

}  // namespace

// --- planar polygons --------------------------------------------------------------------------

float signed_area2(const Polygon& p) {
  double s = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Eigen::Vector2f& a = p[i];
    const Eigen::Vector2f& b = p[(i + 1) % p.size()];
    s += static_cast<double>(a.x()) * b.y() - static_cast<double>(b.x()) * a.y();
  }
  return static_cast<float>(s);
}

Polygon ellipse(const Eigen::Vector2f& centre, const Eigen::Vector2f& radii, int n, float start) {
  Polygon p;
  for (int i = 0; i < n; ++i) {
    const float t = start + 2.f * kPiF * static_cast<float>(i) / static_cast<float>(n);
    p.emplace_back(centre.x() + radii.x() * std::cos(t), centre.y() + radii.y() * std::sin(t));
  }
  return p;
}

Polygon arc(const Eigen::Vector2f& centre, const Eigen::Vector2f& radii, float t0, float t1,
            int n) {
  Polygon p;
  for (int i = 0; i <= n; ++i) {
    const float t = t0 + (t1 - t0) * static_cast<float>(i) / static_cast<float>(n);
    p.emplace_back(centre.x() + radii.x() * std::cos(t), centre.y() + radii.y() * std::sin(t));
  }
  return p;
}

std::vector<Eigen::Vector3i> triangulate(const std::vector<Polygon>& loops) {
  if (loops.empty() || loops[0].size() < 3)
    throw std::invalid_argument("triangulate: the outline needs at least 3 points");
  std::vector<Vec2d> pts;
  std::vector<std::vector<int>> idx;
  Eigen::AlignedBox2d bounds;
  for (std::size_t l = 0; l < loops.size(); ++l) {
    std::vector<int> loop;
    for (const Eigen::Vector2f& p : loops[l]) {
      loop.push_back(static_cast<int>(pts.size()));
      pts.push_back(p.cast<double>());
      bounds.extend(pts.back());
    }
    // The outline counter-clockwise, holes clockwise.
    if ((signed_area2(loops[l]) > 0) != (l == 0)) std::reverse(loop.begin(), loop.end());
    idx.push_back(std::move(loop));
  }
  const double eps = 1e-12 * bounds.sizes().squaredNorm();

  std::vector<std::size_t> order;
  for (std::size_t h = 1; h < idx.size(); ++h) {
    if (idx[h].size() >= 3) order.push_back(h);
  }
  auto max_x = [&](std::size_t h) {
    double m = -std::numeric_limits<double>::infinity();
    for (int i : idx[h]) m = std::max(m, pts[i].x());
    return m;
  };
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return max_x(a) > max_x(b); });

  std::vector<int> poly = idx[0];
  std::vector<bool> merged(idx.size(), false);
  for (std::size_t h : order) {
    const std::vector<int>& hole = idx[h];
    int mi = 0;
    for (int i = 1; i < static_cast<int>(hole.size()); ++i) {
      if (pts[hole[i]].x() > pts[hole[mi]].x()) mi = i;
    }
    const Vec2d& m = pts[hole[mi]];
    // Edges that could block a bridge: the polygon so far and every hole not yet merged.
    std::vector<std::pair<int, int>> edges;
    for (std::size_t i = 0; i < poly.size(); ++i)
      edges.emplace_back(poly[i], poly[(i + 1) % poly.size()]);
    for (std::size_t o : order) {
      if (merged[o]) continue;
      for (std::size_t i = 0; i < idx[o].size(); ++i)
        edges.emplace_back(idx[o][i], idx[o][(i + 1) % idx[o].size()]);
    }
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    const int np = static_cast<int>(poly.size());
    for (int i = 0; i < np; ++i) {
      const Vec2d& v = pts[poly[i]];
      const double d = (v - m).squaredNorm();
      if (d >= best_d) continue;
      if (!in_cone(pts[poly[(i + np - 1) % np]], v, pts[poly[(i + 1) % np]], m)) continue;
      bool blocked = false;
      for (const auto& [e0, e1] : edges) {
        const Vec2d &a = pts[e0], &b = pts[e1];
        if (a == v || b == v || a == m || b == m) continue;
        if (segments_touch(v, m, a, b)) {
          blocked = true;
          break;
        }
      }
      if (!blocked) best = i, best_d = d;
    }
    REORIENT_CHECK(best >= 0, "triangulate: a hole cannot be joined to the outline");
    std::vector<int> joined(poly.begin(), poly.begin() + best + 1);
    for (std::size_t k = 0; k <= hole.size(); ++k) joined.push_back(hole[(mi + k) % hole.size()]);
    joined.insert(joined.end(), poly.begin() + best, poly.end());
    poly = std::move(joined);
    merged[h] = true;
  }
  return EarClipper(pts, eps).run(poly);
}

Mesh extrude(const Polygon& outer, const std::vector<Polygon>& holes, float z0, float z1,
             const std::vector<Boss>& bosses) {
  REORIENT_CHECK(z1 > z0, "extrude: z1 must exceed z0");
  Mesh m;
  // Prism loops (outline, holes): a bottom and a top vertex per point.
  std::vector<Polygon> prism{outer};
  prism.insert(prism.end(), holes.begin(), holes.end());
  std::vector<int> bottom_of, top_of;  // per concatenated prism point
  for (const Polygon& loop : prism) {
    for (const Eigen::Vector2f& p : loop) {
      bottom_of.push_back(static_cast<int>(m.vertices.size()));
      m.vertices.emplace_back(p.x(), p.y(), z0);
      top_of.push_back(static_cast<int>(m.vertices.size()));
      m.vertices.emplace_back(p.x(), p.y(), z1);
    }
  }
  // Side walls between the rings lo (below) and hi (above) of a loop, facing away from the
  // solid, which lies left of the index order when `solid_left`, right of it otherwise.
  auto walls = [&](const std::vector<int>& lo, const std::vector<int>& hi, bool solid_left) {
    const int n = static_cast<int>(lo.size());
    for (int i = 0; i < n; ++i) {
      const int j = (i + 1) % n;
      if (solid_left)
        add_quad(&m, lo[i], lo[j], hi[j], hi[i]);
      else
        add_quad(&m, lo[j], lo[i], hi[i], hi[j]);
    }
  };
  std::size_t offset = 0;
  for (std::size_t l = 0; l < prism.size(); ++l) {
    const std::size_t n = prism[l].size();
    std::vector<int> lo(bottom_of.begin() + offset, bottom_of.begin() + offset + n);
    std::vector<int> hi(top_of.begin() + offset, top_of.begin() + offset + n);
    // The solid lies left of a counter-clockwise outline and right of a counter-clockwise hole.
    walls(lo, hi, (signed_area2(prism[l]) > 0) == (l == 0));
    offset += n;
  }
  // One cap (top or bottom) with the bosses of that side.
  auto cap = [&](bool top_side) {
    const float z = top_side ? z1 : z0;
    std::vector<Polygon> loops = prism;
    std::vector<int> vert = top_side ? top_of : bottom_of;
    for (const Boss& b : bosses) {
      const float h = top_side ? b.top : b.bottom;
      if (h <= 0.f) continue;
      const float zb = top_side ? z + h : z - h;
      std::vector<int> base, end;
      for (const Eigen::Vector2f& p : b.outline) {
        base.push_back(static_cast<int>(m.vertices.size()));
        m.vertices.emplace_back(p.x(), p.y(), z);
        end.push_back(static_cast<int>(m.vertices.size()));
        m.vertices.emplace_back(p.x(), p.y(), zb);
      }
      const bool ccw = signed_area2(b.outline) > 0;
      if (top_side)
        walls(base, end, ccw);
      else
        walls(end, base, ccw);
      for (const Eigen::Vector3i& t : triangulate({b.outline})) {
        if (top_side)
          m.faces.emplace_back(end[t[0]], end[t[1]], end[t[2]]);
        else
          m.faces.emplace_back(end[t[0]], end[t[2]], end[t[1]]);
      }
      loops.push_back(b.outline);
      vert.insert(vert.end(), base.begin(), base.end());
    }
    for (const Eigen::Vector3i& t : triangulate(loops)) {
      if (top_side)
        m.faces.emplace_back(vert[t[0]], vert[t[1]], vert[t[2]]);
      else
        m.faces.emplace_back(vert[t[0]], vert[t[2]], vert[t[1]]);
    }
  };
  cap(true);
  cap(false);
  return m;
}

}  // namespace reorient::mesh_build
