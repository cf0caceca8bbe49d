#include "engine/scene/point_sensor.h"

#include "engine/core/isa_variants.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace reorient {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

/// Pixel rectangle [x0, x1] x [y0, y1] (inclusive) that a sphere can cover; empty when x0 > x1.
struct Rect {
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
  bool empty() const { return x0 > x1 || y0 > y1; }
  bool overlaps(const Rect& o) const {
    return !empty() && !o.empty() && x0 <= o.x1 && o.x0 <= x1 && y0 <= o.y1 && o.y0 <= y1;
  }
};

/// A conservative bound of the sphere (camera frame centre c, radius r) in the image: x/z and
/// y/z of a point of the sphere's bounding box are extreme at its corners. A sphere reaching
/// the near plane covers the whole image (as far as this bound knows).
Rect sphere_rect(const Eigen::Vector3f& c, float r, const render::Camera& cam) {
  const render::Intrinsics& k = cam.intrinsics;
  Rect out;
  if (c.z() + r <= cam.near_m) return out;  // behind the camera
  if (c.z() - r <= cam.near_m) return {0, 0, k.width - 1, k.height - 1};
  const float z0 = c.z() - r, z1 = c.z() + r;
  const float ux0 = std::min((c.x() - r) / z0, (c.x() - r) / z1);
  const float ux1 = std::max((c.x() + r) / z0, (c.x() + r) / z1);
  const float vy0 = std::min((c.y() - r) / z0, (c.y() - r) / z1);
  const float vy1 = std::max((c.y() + r) / z0, (c.y() + r) / z1);
  out.x0 = std::max(0, static_cast<int>(std::floor(k.fx * ux0 + k.cx)));
  out.x1 = std::min(k.width - 1, static_cast<int>(std::floor(k.fx * ux1 + k.cx)));
  out.y0 = std::max(0, static_cast<int>(std::floor(k.fy * vy0 + k.cy)));
  out.y1 = std::min(k.height - 1, static_cast<int>(std::floor(k.fy * vy1 + k.cy)));
  return out;
}

/// A rigid pose into the camera, its pinhole and the pixel rectangle, for project().
struct Projection {
  float r[9], t[3];  // row-major rotation (times the scale) and translation
  float fx, fy, cx, cy, near, x0, y0, x1, y1;
  int rx0, ry0, rw;
};

/// pixel[i] = the rectangle-relative pixel of sample i, or -1 when it is behind the near plane
/// or outside the rectangle; depth[i] = its camera z.
template <int W>
[[gnu::always_inline]] inline void project_body(const float* __restrict x,
                                                const float* __restrict y,
                                                const float* __restrict z, std::int64_t n,
                                                const Projection& p, int* __restrict pixel,
                                                float* __restrict depth) {
  for (std::int64_t i = 0; i < n; ++i) {
    const float X = p.r[0] * x[i] + p.r[1] * y[i] + p.r[2] * z[i] + p.t[0];
    const float Y = p.r[3] * x[i] + p.r[4] * y[i] + p.r[5] * z[i] + p.t[1];
    const float Z = p.r[6] * x[i] + p.r[7] * y[i] + p.r[8] * z[i] + p.t[2];
    const float iz = 1.f / Z;
    const float uf = p.fx * X * iz + p.cx, vf = p.fy * Y * iz + p.cy;
    const bool ok = Z > p.near && uf >= p.x0 && uf < p.x1 && vf >= p.y0 && vf < p.y1;
    // Converted only where in range (the others would be undefined behaviour).
    const int u = static_cast<int>(ok ? uf : p.x0), v = static_cast<int>(ok ? vf : p.y0);
    pixel[i] = ok ? (v - p.ry0) * p.rw + (u - p.rx0) : -1;
    depth[i] = Z;
  }
}

REORIENT_ISA_VARIANTS(void, project,
                      (const float* x, const float* y, const float* z, std::int64_t n,
                       const Projection& p, int* pixel, float* depth),
                      (x, y, z, n, p, pixel, depth), project_body<W>)

void project(const float* x, const float* y, const float* z, std::int64_t n, const Projection& p,
             int* pixel, float* depth) {
  REORIENT_ISA_CALL(project, (x, y, z, n, p, pixel, depth));
}

/// Projects the samples of the faces of `s` that face the camera, posed by `m` (samples frame
/// -> camera, times `scale`), into the rectangle's depth buffer, keeping the nearest per pixel
/// (and its index when `index` is non-null). Samples are visited in index order and a nearer
/// one replaces the kept one only when strictly nearer.
/// The buffer is `rect` in cells of `cell` x `cell` pixels. A cluster is skipped when its
/// sphere lies entirely beyond `far` (camera z) or outside `rect`; with one cluster nothing is
/// tested (the caller tested the whole mesh).
void splat(const SurfaceSamples& s, const Eigen::Isometry3f& m, float scale,
           const render::Camera& cam, const Rect& rect, int cell, float far, float* depth,
           int* index, PointSensor::Workspace* ws) {
  constexpr std::int64_t kBlock = 512;
  const Eigen::Matrix3f Rs = m.linear() * scale;
  const Eigen::Vector3f t = m.translation();
  // The camera centre in the samples' frame: a face is seen from its front when the camera lies
  // on the side its normal points to.
  const Eigen::Vector3f eye = m.linear().transpose() * (-t) / scale;
  const render::Intrinsics& k = cam.intrinsics;
  Projection p;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) p.r[3 * r + c] = Rs(r, c);
    p.t[r] = t(r);
  }
  // In cell units: a pixel coordinate divided by the cell (exact for a power of two).
  const float inv = 1.f / static_cast<float>(cell);
  const Rect buf{rect.x0 / cell, rect.y0 / cell, rect.x1 / cell, rect.y1 / cell};
  p.fx = k.fx * inv;
  p.fy = k.fy * inv;
  p.cx = k.cx * inv;
  p.cy = k.cy * inv;
  p.near = cam.near_m;
  p.x0 = static_cast<float>(buf.x0);
  p.y0 = static_cast<float>(buf.y0);
  p.x1 = static_cast<float>(buf.x1 + 1);
  p.y1 = static_cast<float>(buf.y1 + 1);
  p.rx0 = buf.x0;
  p.ry0 = buf.y0;
  p.rw = buf.x1 - buf.x0 + 1;
  ws->pixel.resize(kBlock);
  ws->depth.resize(kBlock);
  auto run = [&](std::int64_t a, std::int64_t b) {  // samples [a, b), all of front faces
    for (std::int64_t s0 = a; s0 < b; s0 += kBlock) {
      const std::int64_t n = std::min(kBlock, b - s0);
      project(s.x.data() + s0, s.y.data() + s0, s.z.data() + s0, n, p, ws->pixel.data(),
              ws->depth.data());
      for (std::int64_t j = 0; j < n; ++j) {
        const int px = ws->pixel[j];
        if (px >= 0 && ws->depth[j] < depth[px]) {
          depth[px] = ws->depth[j];
          if (index) index[px] = static_cast<int>(s0 + j);
        }
      }
    }
  };
  std::int64_t open = -1;  // start of the current run of front faces' samples
  auto close = [&](std::uint32_t f) {
    if (open < 0) return;
    run(open, s.begin[f]);
    open = -1;
  };
  const bool cull = s.clusters.size() > 1;
  for (const SurfaceSamples::Cluster& c : s.clusters) {
    if (cull) {
      const Eigen::Vector3f cc = Rs * c.centre + t;
      const float cr = scale * c.radius;
      if (cc.z() - cr > far || !sphere_rect(cc, cr, cam).overlaps(rect)) {
        close(c.face_begin);
        continue;
      }
    }
    for (std::uint32_t f = c.face_begin; f < c.face_end; ++f) {
      const bool front = s.normal[f].dot(eye - s.anchor[f]) > 0.f;
      if (front && open < 0) open = s.begin[f];
      if (!front) close(f);
    }
  }
  close(static_cast<std::uint32_t>(s.faces()));
}

/// Sphere around points [a, b) of s: the centre of their box, the farthest one's distance.
void bound(const SurfaceSamples& s, std::size_t a, std::size_t b, Eigen::Vector3f* centre,
           float* radius) {
  Eigen::AlignedBox3f box;
  for (std::size_t i = a; i < b; ++i) box.extend(s.position[i]);
  *centre = box.center();
  *radius = 0;
  for (std::size_t i = a; i < b; ++i) *radius = std::max(*radius, (s.position[i] - *centre).norm());
}

/// 10 bits of each coordinate interleaved (x lowest).
std::uint32_t morton(std::uint32_t x, std::uint32_t y, std::uint32_t z) {
  auto spread = [](std::uint32_t v) {
    v &= 0x3ff;
    v = (v | (v << 16)) & 0x030000ff;
    v = (v | (v << 8)) & 0x0300f00f;
    v = (v | (v << 4)) & 0x030c30c3;
    v = (v | (v << 2)) & 0x09249249;
    return v;
  };
  return spread(x) | (spread(y) << 1) | (spread(z) << 2);
}

}  // namespace

SurfaceSamples sample_oriented_surface(const Mesh& mesh, double spacing_m, Rng& rng) {
  if (!(spacing_m > 0)) throw std::invalid_argument("sample_oriented_surface: spacing must be > 0");
  const double per_m2 = 1.0 / (spacing_m * spacing_m);
  SurfaceSamples s;
  double carry = 0;  // running expected count minus samples drawn
  double total = 0;
  s.begin.push_back(0);
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& F = mesh.faces[f];
    const Eigen::Vector3f& a = mesh.vertices[F[0]];
    const Eigen::Vector3f e1 = mesh.vertices[F[1]] - a, e2 = mesh.vertices[F[2]] - a;
    const Eigen::Vector3f nrm = e1.cross(e2);
    const double area = 0.5 * nrm.norm();
    if (!(area > 0)) continue;
    total += area;
    carry += area * per_m2;
    const long n = static_cast<long>(std::floor(carry));
    carry -= static_cast<double>(n);
    for (long i = 0; i < n; ++i) {
      float b1 = static_cast<float>(rng.uniform()), b2 = static_cast<float>(rng.uniform());
      if (b1 + b2 > 1.f) {
        b1 = 1.f - b1;
        b2 = 1.f - b2;
      }
      s.position.push_back(a + b1 * e1 + b2 * e2);
      s.color.push_back(color_at(mesh, f, b1, b2));
    }
    s.normal.push_back(nrm.normalized());
    s.anchor.push_back(a);
    s.begin.push_back(static_cast<std::uint32_t>(s.position.size()));
  }
  for (const Eigen::Vector3f& q : s.position) {
    s.x.push_back(q.x());
    s.y.push_back(q.y());
    s.z.push_back(q.z());
  }
  if (!(total > 0)) throw std::invalid_argument("sample_oriented_surface: the mesh has no area");
  const Eigen::AlignedBox3f box = bounding_box(mesh);
  s.centre = box.center();
  for (const Eigen::Vector3f& v : mesh.vertices)
    s.radius = std::max(s.radius, (v - s.centre).norm());
  s.clusters.push_back({0, static_cast<std::uint32_t>(s.faces()), s.centre, s.radius});
  return s;
}

void cluster_faces(SurfaceSamples* s, std::size_t target_samples) {
  if (target_samples == 0) throw std::invalid_argument("cluster_faces: target_samples must be > 0");
  // 1. The faces that own samples, keyed by the Morton code of their samples' mean in the box.
  Eigen::AlignedBox3f box;
  for (const Eigen::Vector3f& q : s->position) box.extend(q);
  const Eigen::Vector3f lo = box.min();
  const Eigen::Vector3f span = (box.max() - lo).cwiseMax(1e-9f);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> keyed;  // (code, face)
  for (std::size_t f = 0; f < s->faces(); ++f) {
    const std::uint32_t a = s->begin[f], b = s->begin[f + 1];
    if (a == b) continue;
    Eigen::Vector3f mean = Eigen::Vector3f::Zero();
    for (std::uint32_t i = a; i < b; ++i) mean += s->position[i];
    mean /= static_cast<float>(b - a);
    const Eigen::Vector3f u = ((mean - lo).cwiseQuotient(span) * 1023.f).cwiseMax(0.f).cwiseMin(1023.f);
    keyed.push_back({morton(static_cast<std::uint32_t>(u.x()), static_cast<std::uint32_t>(u.y()),
                            static_cast<std::uint32_t>(u.z())),
                     static_cast<std::uint32_t>(f)});
  }
  std::stable_sort(keyed.begin(), keyed.end());
  // 2. The faces and their samples in that order.
  SurfaceSamples r;
  r.centre = s->centre;
  r.radius = s->radius;
  r.begin.push_back(0);
  for (const auto& [code, f] : keyed) {
    for (std::uint32_t i = s->begin[f]; i < s->begin[f + 1]; ++i) {
      r.position.push_back(s->position[i]);
      r.color.push_back(s->color[i]);
      r.x.push_back(s->x[i]);
      r.y.push_back(s->y[i]);
      r.z.push_back(s->z[i]);
    }
    r.normal.push_back(s->normal[f]);
    r.anchor.push_back(s->anchor[f]);
    r.begin.push_back(static_cast<std::uint32_t>(r.position.size()));
  }
  // 3. Consecutive faces until a cluster holds target_samples samples.
  for (std::uint32_t f = 0; f < r.faces();) {
    SurfaceSamples::Cluster c;
    c.face_begin = f;
    while (f < r.faces() && r.begin[f] - r.begin[c.face_begin] < target_samples) ++f;
    c.face_end = f;
    bound(r, r.begin[c.face_begin], r.begin[c.face_end], &c.centre, &c.radius);
    r.clusters.push_back(c);
  }
  *s = std::move(r);
}

PointSensor::PointSensor(const std::vector<render::Camera>& cameras, const Mesh& object,
                         const std::vector<Mesh>& links, const Options& options,
                         std::uint64_t seed)
    : cameras_(cameras), hand_cell_(options.hand_cell) {
  if (cameras.empty()) throw std::invalid_argument("PointSensor: no cameras");
  if (options.hand_cell < 1)
    throw std::invalid_argument("PointSensor: hand_cell must be >= 1, got " +
                                std::to_string(options.hand_cell));
  for (const auto& c : cameras) {
    if (c.intrinsics.width != cameras[0].intrinsics.width ||
        c.intrinsics.height != cameras[0].intrinsics.height)
      throw std::invalid_argument("PointSensor: the cameras differ in resolution");
    camera_from_world_.push_back(c.world_from_camera.inverse());
  }
  Rng rng(seed);
  object_ = sample_oriented_surface(object, options.spacing_m, rng);
  for (const Mesh& m : links) {
    links_.push_back(sample_oriented_surface(m, options.hand_spacing_m, rng));
    if (options.cluster_samples > 0) cluster_faces(&links_.back(), options.cluster_samples);
  }
}

std::size_t PointSensor::hand_samples() const {
  std::size_t n = 0;
  for (const auto& l : links_) n += l.size();
  return n;
}

void PointSensor::sense(const Eigen::Isometry3f& object_pose, float scale,
                        const std::vector<Eigen::Isometry3f>& links, Workspace* ws,
                        PointCloud* out) const {
  if (links.size() != links_.size())
    throw std::invalid_argument("PointSensor::sense: " + std::to_string(links.size()) +
                                " link poses for " + std::to_string(links_.size()) + " links");
  for (std::size_t c = 0; c < cameras_.size(); ++c) {
    const render::Camera& cam = cameras_[c];
    // 1. Where the object can appear: its bounding sphere's rectangle, and its far depth.
    const Eigen::Isometry3f m = camera_from_world_[c] * object_pose;
    const Eigen::Vector3f oc = m * (scale * object_.centre);
    const float orad = scale * object_.radius;
    const Rect rect = sphere_rect(oc, orad, cam);
    if (rect.empty()) continue;
    const int rw = rect.x1 - rect.x0 + 1, rh = rect.y1 - rect.y0 + 1;
    const std::size_t npx = static_cast<std::size_t>(rw) * rh;
    const int q = hand_cell_;
    const int cw = rect.x1 / q - rect.x0 / q + 1, ch = rect.y1 / q - rect.y0 / q + 1;
    ws->object_depth.assign(npx, kInf);
    ws->hand_depth.assign(static_cast<std::size_t>(cw) * ch, kInf);
    ws->object_index.assign(npx, -1);
    ws->cell_of_column.resize(rw);
    ws->cell_of_row.resize(rh);
    for (int i = 0; i < rw; ++i) ws->cell_of_column[i] = (rect.x0 + i) / q - rect.x0 / q;
    for (int i = 0; i < rh; ++i) ws->cell_of_row[i] = ((rect.y0 + i) / q - rect.y0 / q) * cw;
    // 2. The nearest front-facing object sample per pixel.
    splat(object_, m, scale, cam, rect, 1, kInf, ws->object_depth.data(),
          ws->object_index.data(), ws);
    // 3. The nearest hand sample per pixel, for the links that can hide part of the object.
    const float far = oc.z() + orad;
    for (std::size_t l = 0; l < links_.size(); ++l) {
      const SurfaceSamples& s = links_[l];
      const Eigen::Isometry3f ml = camera_from_world_[c] * links[l];
      const Eigen::Vector3f lc = ml * s.centre;
      if (lc.z() - s.radius > far) continue;  // entirely behind the object
      if (!sphere_rect(lc, s.radius, cam).overlaps(rect)) continue;
      splat(s, ml, 1.f, cam, rect, q, far, ws->hand_depth.data(), nullptr, ws);
    }
    // 4. Object samples nearer than the hand, as world points.
    for (int y = 0; y < rh; ++y) {
      const float* hand_row = ws->hand_depth.data() + ws->cell_of_row[y];
      for (int x = 0; x < rw; ++x) {
        const std::size_t px = static_cast<std::size_t>(y) * rw + x;
        const int i = ws->object_index[px];
        if (i < 0 || !(ws->object_depth[px] < hand_row[ws->cell_of_column[x]])) continue;
        out->push_back(object_pose * (scale * object_.position[i]), object_.color[i]);
      }
    }
  }
}

}  // namespace reorient
