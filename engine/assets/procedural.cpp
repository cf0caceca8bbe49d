// The object library's entry points and the three objects built from boxes and bodies of
// revolution: Rubik's cube, tuna can, large marker.
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>

#include "engine/assets/mesh_builders.h"
#include "engine/assets/objects.h"
#include "engine/assets/procedural_objects.h"
#include "engine/core/error.h"
#include "engine/core/numbers.h"
#include "engine/core/strings.h"

namespace reorient {

namespace procedural {
namespace {

using Eigen::Vector2f;
using Eigen::Vector3f;
using mesh_build::rgb255;

// Angle about +z in degrees, [0, 360).
float azimuth_deg(const Vector3f& p) {
  const float a = std::atan2(p.y(), p.x()) * 180.f / kPiF;
  return a < 0.f ? a + 360.f : a;
}

// a - b wrapped to [-180, 180) degrees.
float delta_deg(float a, float b) { return std::remainder(a - b, 360.f); }

bool in_ellipse(float du, float dv, float ru, float rv) {
  return (du / ru) * (du / ru) + (dv / rv) * (dv / rv) <= 1.f;
}

}  // namespace

ObjectModel finish_object(std::string name, Mesh mesh_mm, double mass_kg,
                          const Vector3f& extents_mm) {
  for (Vector3f& v : mesh_mm.vertices) v *= 1e-3f;
  mesh_build::centre_on_bbox(&mesh_mm);
  mesh_mm.check();
  ObjectModel model;
  model.name = std::move(name);
  model.mesh = std::move(mesh_mm);
  model.mass_kg = mass_kg;
  model.extents = extents_mm * 1e-3f;
  return model;
}

// A 57 mm cube: 3 x 3 stickers per face on a black body with rounded edges. Stickers are
// face colours of the subdivided cube; the standard scheme with white on top and green at the
// front (-y) puts red right (+x), blue at the back, orange left, yellow at the bottom.
ObjectModel rubiks_cube() {
  constexpr float kHalf = 28.5f, kRound = 1.0f, kSticker = 8.3f, kPitch = 19.f;
  std::vector<float> lines;
  for (float c : {-kPitch, 0.f, kPitch}) {
    lines.push_back(c - kSticker);
    lines.push_back(c + kSticker);
  }
  // Rounded bands at both ends, three tan-spaced steps each (see rounded_box).
  std::vector<float> axis;
  const float inner = kHalf - kRound;
  for (int s = 3; s >= 1; --s) axis.push_back(-inner - kRound * std::tan(kPiF / 4.f * s / 3.f));
  axis.push_back(-inner);
  axis.insert(axis.end(), lines.begin(), lines.end());
  axis.push_back(inner);
  for (int s = 1; s <= 3; ++s) axis.push_back(inner + kRound * std::tan(kPiF / 4.f * s / 3.f));
  Mesh m = mesh_build::grid_box(axis, axis, axis);

  const Vector3f kColors[3][2] = {
      {rgb255(255, 88, 0), rgb255(183, 18, 52)},    // -x orange, +x red
      {rgb255(0, 155, 72), rgb255(0, 70, 173)},     // -y green, +y blue
      {rgb255(255, 213, 0), rgb255(245, 245, 240)}  // -z yellow, +z white
  };
  auto on_sticker = [&](float t) {
    for (float c : {-kPitch, 0.f, kPitch})
      if (std::abs(t - c) < kSticker) return true;
    return false;
  };
  mesh_build::paint_faces(&m, [&](const Vector3f& c, const Vector3f& n) -> Vector3f {
    int a = 0;
    n.cwiseAbs().maxCoeff(&a);
    const float u = c[(a + 1) % 3], w = c[(a + 2) % 3];
    if (std::abs(c[a]) < kHalf - 1e-3f || !on_sticker(u) || !on_sticker(w))
      return rgb255(22, 22, 24);
    return kColors[a][n[a] > 0 ? 1 : 0];
  });
  mesh_build::round_box_edges(&m, Vector3f::Constant(kHalf), kRound);
  return finish_object("rubiks_cube", std::move(m), 0.094, Vector3f::Constant(57.f));
}

// A 85.6 x 33.5 mm can: rims, recessed lids, a printed label whose logo patch, stripes and
// barcode break the symmetry about the axis, and a pull-tab ring on the top lid.
ObjectModel tuna_can() {
  constexpr float kRim = 42.8f, kBody = 42.3f, kH = 16.75f, kLid = 15.8f;
  mesh_build::Profile p{{0.f, -kLid}};
  for (float r : {8.f, 16.f, 24.f, 32.f, 36.f}) p.emplace_back(r, -kLid);
  p.insert(
      p.end(),
      {{38.5f, -kLid}, {39.8f, -16.3f}, {41.f, -kH}, {kRim, -kH}, {kRim, -15.6f}, {kBody, -15.f}});
  for (int k = 0; k <= 29; ++k) p.emplace_back(kBody, -14.5f + static_cast<float>(k));
  p.insert(p.end(),
           {{kBody, 15.f}, {kRim, 15.6f}, {kRim, kH}, {41.f, kH}, {39.8f, 16.3f}, {38.5f, kLid}});
  for (float r : {36.f, 32.f, 24.f, 16.f, 8.f}) p.emplace_back(r, kLid);
  p.emplace_back(0.f, kLid);
  Mesh can = mesh_build::revolve(p, 144);

  const Vector3f lid = rgb255(168, 170, 176), rim = rgb255(196, 198, 204);
  const Vector3f blue = rgb255(20, 62, 150), yellow = rgb255(250, 205, 40);
  const Vector3f red = rgb255(210, 40, 40), white = rgb255(245, 245, 240);
  const Vector3f black = rgb255(25, 25, 25);
  mesh_build::paint_faces(&can, [&](const Vector3f& c, const Vector3f& n) -> Vector3f {
    const float r = c.head<2>().norm();
    if (std::abs(n.z()) > 0.7f) return (r > 32.f && r < 36.f) ? rim : lid;  // score ring
    if (std::abs(c.z()) > 14.5f || r > kBody + 0.05f) return rim;
    const float th = azimuth_deg(c), z = c.z();
    if (in_ellipse(delta_deg(th, 355.f), z - 2.f, 24.f, 5.f)) return red;    // fish
    if (in_ellipse(delta_deg(th, 0.f), z - 1.f, 50.f, 11.f)) return yellow;  // logo patch
    if (th > 200.f && th < 235.f && z > -8.f && z < 5.f)  // barcode, 2.5 degree bars
      return static_cast<int>(std::floor((th - 200.f) / 2.5f)) % 2 == 0 ? black : white;
    if (std::abs(z) > 10.5f && std::abs(z) < 13.5f && th > 70.f && th < 330.f) return white;
    return blue;
  });

  // Pull tab: a ring joined to a tongue that ends at a rivet near the lid centre.
  const Vector2f ring_c(17.f, 0.f), tongue_c(3.f, 0.f);
  constexpr float kRingR = 9.f, kTongue = 5.f;
  const float junction = std::asin(kTongue / kRingR);
  mesh_build::Polygon tab{{3.f, -kTongue}};
  const mesh_build::Polygon ring =
      mesh_build::arc(ring_c, {kRingR, kRingR}, kPiF + junction, 3.f * kPiF - junction, 40);
  tab.insert(tab.end(), ring.begin(), ring.end());
  const mesh_build::Polygon end =
      mesh_build::arc(tongue_c, {kTongue, kTongue}, kPiF / 2.f, 1.5f * kPiF, 12);
  tab.insert(tab.end(), end.begin(), end.end() - 1);
  const mesh_build::Polygon hole = mesh_build::ellipse(ring_c, {6.f, 6.f}, 32);
  mesh_build::Boss rivet{mesh_build::ellipse(tongue_c, {2.f, 2.f}, 16), 0.35f, 0.f};
  Mesh tab_mesh = mesh_build::extrude(tab, {hole}, kLid, kLid + 0.45f, {rivet});
  const Vector3f tab_metal = rgb255(214, 216, 222), rivet_metal = rgb255(120, 122, 128);
  mesh_build::paint_faces(&tab_mesh, [&](const Vector3f& c, const Vector3f&) {
    return c.z() > kLid + 0.46f ? rivet_metal : tab_metal;  // only the rivet rises higher
  });
  append(&can, tab_mesh);
  return finish_object("tuna_can", std::move(can), 0.171, {85.6f, 85.6f, 33.5f});
}

// A 121 mm marker along +y: white barrel with a blue label on one side, black cap with a clip.
ObjectModel large_marker() {
  constexpr float kBarrel = 9.3f, kCap = 9.7f, kHalfLen = 60.5f, kCapStart = 21.f;
  // Built along +z, then turned so that +z becomes +y.
  mesh_build::Profile p{
      {0.f, -kHalfLen}, {4.5f, -kHalfLen}, {7.5f, -60.2f}, {8.8f, -59.4f}, {kBarrel, -58.f}};
  for (float z = -57.f; z <= kCapStart + 1e-3f; z += 2.f) p.emplace_back(kBarrel, z);
  for (float z = kCapStart; z <= 57.f + 1e-3f; z += 3.f) p.emplace_back(kCap, z);
  p.insert(p.end(),
           {{9.5f, 58.5f}, {8.8f, 59.6f}, {7.5f, 60.2f}, {4.5f, kHalfLen}, {0.f, kHalfLen}});
  Mesh m = mesh_build::revolve(p, 96);
  const Vector3f white = rgb255(242, 242, 236), cap = rgb255(24, 24, 27);
  const Vector3f label = rgb255(30, 85, 205), plug = rgb255(95, 95, 100);
  mesh_build::paint_faces(&m, [&](const Vector3f& c, const Vector3f&) -> Vector3f {
    if (c.z() > kCapStart - 0.01f) return cap;
    if (c.z() < -57.f) return plug;
    const float th = azimuth_deg(c);
    if (th > 140.f && th < 220.f && c.z() > -43.f && c.z() < 9.f)
      return c.z() > -21.f && c.z() < -17.f ? cap : label;  // label with a black text band
    return white;
  });
  // Clip on the +x side of the cap: outline in the (x, z) plane, 5 mm wide along y.
  const mesh_build::Polygon clip{{10.1f, 28.f}, {11.3f, 28.5f}, {11.3f, 56.5f},
                                 {8.9f, 56.5f}, {8.9f, 46.f},   {10.1f, 45.f}};
  Mesh clip_mesh = mesh_build::extrude(clip, {}, -2.5f, 2.5f);
  transform(&clip_mesh, mesh_build::frame(Vector3f::UnitX(), Vector3f::UnitZ()), Vector3f::Zero());
  mesh_build::paint_faces(&clip_mesh,
                          [&](const Vector3f&, const Vector3f&) { return rgb255(36, 36, 40); });
  append(&m, clip_mesh);
  transform(&m, mesh_build::frame(Vector3f::UnitX(), -Vector3f::UnitZ()), Vector3f::Zero());
  return finish_object("large_marker", std::move(m), 0.0158, {21.f, 121.f, 19.4f});
}

}  // namespace procedural

namespace {

using Builder = ObjectModel (*)();

const std::vector<std::pair<std::string, Builder>>& builders() {
  static const std::vector<std::pair<std::string, Builder>> kBuilders = {
      {"peach", procedural::peach},
      {"pear", procedural::pear},
      {"rubiks_cube", procedural::rubiks_cube},
      {"tuna_can", procedural::tuna_can},
      {"medium_clamp", procedural::medium_clamp},
      {"scissors", procedural::scissors},
      {"large_marker", procedural::large_marker},
  };
  return kBuilders;
}

}  // namespace

const std::vector<std::string>& object_names() {
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> names;
    for (const auto& [name, _] : builders()) names.push_back(name);
    return names;
  }();
  return kNames;
}

ObjectModel make_object(const std::string& name) {
  for (const auto& [n, build] : builders()) {
    if (n == name) return build();
  }
  throw std::invalid_argument("unknown object \"" + name + "\" (valid: " + join(object_names()) +
                              ")");
}

const ObjectModel& library_object(const std::string& name) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<const ObjectModel>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(name);
  if (it == cache.end()) {
    it = cache.emplace(name, std::make_unique<const ObjectModel>(make_object(name))).first;
  }
  return *it->second;
}

}  // namespace reorient
