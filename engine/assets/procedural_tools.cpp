// Medium clamp and scissors: extruded outlines coloured by a planar texture (their flat faces are
// triangulated into long triangles, so colour regions cannot follow face boundaries).
#include <cmath>
#include <vector>

#include "engine/assets/mesh_builders.h"
#include "engine/assets/procedural_objects.h"
#include "engine/core/numbers.h"

namespace reorient::procedural {
namespace {

using Eigen::AlignedBox2f;
using Eigen::Vector2f;
using Eigen::Vector3f;
using mesh_build::Polygon;
using mesh_build::rgb255;

// Scissors, one half in its own frame: blade along +y from the pivot at the origin, the
// handle loop towards +x and -y, the whole half above z = 0.
constexpr float kJunctionY = -10.f;
const Vector2f kLoopCentre(24.f, -60.f);
const Vector2f kLogo(10.f, -22.f);

Mesh scissors_half() {
  const Polygon blade{{5.5f, kJunctionY}, {6.5f, -2.f},   {6.5f, 6.f},        {5.5f, 30.f},
                      {4.2f, 60.f},       {2.6f, 90.f},   {1.2f, 106.f},      {0.2f, 112.f},
                      {-0.8f, 111.f},     {-2.4f, 100.f}, {-4.2f, 75.f},      {-5.6f, 45.f},
                      {-6.5f, 15.f},      {-6.8f, 2.f},   {-6.3f, kJunctionY}};
  const mesh_build::Boss screw{mesh_build::ellipse({0.f, 0.f}, {3.2f, 3.2f}, 24), 0.5f, 0.f};
  Mesh half = mesh_build::extrude(blade, {}, 0.1f, 2.6f, {screw});
  // Handle: a shank from the blade's end (slightly wider, so that no vertex is shared) to an
  // elliptical finger loop.
  const float t1 = 155.f * kPiF / 180.f, t2 = (70.f + 360.f) * kPiF / 180.f;
  Polygon handle{{-6.8f, kJunctionY}};
  const Polygon loop = mesh_build::arc(kLoopCentre, {24.f, 30.f}, t1, t2, 72);
  handle.insert(handle.end(), loop.begin(), loop.end());
  handle.emplace_back(6.f, kJunctionY);
  const Polygon hole = mesh_build::ellipse(kLoopCentre, {16.f, 22.f}, 56);
  append(&half, mesh_build::extrude(handle, {hole}, 0.1f, 8.f));
  return half;
}

// Colour of the half `which` (0 or 1) at xy in its own frame.
Vector3f scissors_color(int which, const Vector2f& xy) {
  if (xy.y() > kJunctionY) return xy.norm() < 3.3f ? rgb255(105, 105, 112) : rgb255(192, 194, 200);
  if (which == 0 && (xy - kLogo).norm() < 3.f) return rgb255(245, 245, 245);
  return which == 0 ? rgb255(32, 92, 196) : rgb255(22, 62, 140);
}

}  // namespace

// A spring clamp 87 x 77 x 29 mm seen from the side in the xy plane: two levers mirrored about
// y = 0, jaws at +x closed on a 2 mm slot, handles spread towards -x, joined by a thicker hub
// (the spring) around the pivot. Orange levers, black grips and hub, grey jaw tips, and a
// white logo on the upper lever only.
ObjectModel medium_clamp() {
  const Polygon upper{{21.5f, 0.f},    {22.5f, 0.9f},   {40.5f, 1.f},   {42.8f, 1.6f},
                      {43.5f, 3.f},    {43.5f, 8.5f},   {42.5f, 9.8f},  {36.f, 11.f},
                      {28.f, 13.5f},   {20.f, 16.f},    {12.f, 18.f},   {4.f, 18.2f},
                      {-4.f, 18.5f},   {-16.f, 25.5f},  {-28.f, 32.5f}, {-38.f, 37.5f},
                      {-41.5f, 38.5f}, {-43.2f, 37.8f}, {-43.5f, 36.f}, {-43.f, 33.5f},
                      {-38.f, 29.f},   {-26.f, 21.5f},  {-14.f, 13.5f}, {-6.f, 8.f},
                      {-3.5f, 5.f},    {-2.5f, 0.f}};
  Polygon outline = upper;  // then the lower lever, mirrored, without the two axis points
  for (int i = static_cast<int>(upper.size()) - 2; i >= 1; --i)
    outline.emplace_back(upper[i].x(), -upper[i].y());
  const Vector2f hub(8.f, 0.f);
  const mesh_build::Boss spring{mesh_build::ellipse(hub, {9.f, 9.f}, 40), 4.5f, 4.5f};
  Mesh m = mesh_build::extrude(outline, {}, -10.f, 10.f, {spring});

  const AlignedBox2f region(Vector2f(-44.5f, -39.5f), Vector2f(44.5f, 39.5f));
  const Vector3f orange = rgb255(236, 108, 18), black = rgb255(28, 28, 30);
  const Vector3f grey = rgb255(150, 152, 158), white = rgb255(242, 242, 242);
  auto texture = mesh_build::paint_texture(256, 228, [&](const Vector2f& uv) {
    const Vector2f p = region.min() + uv.cwiseProduct(region.sizes());
    if ((p - hub).norm() < 9.6f) return black;
    if (p.x() > 37.f) return grey;
    if (p.x() < -22.f) return black;
    if (p.x() > -12.f && p.x() < -3.f && p.y() > 13.5f && p.y() < 17.5f) return white;
    return orange;
  });
  mesh_build::planar_uvs(&m, region, AlignedBox2f(Vector2f(0, 0), Vector2f(1, 1)), texture);
  return finish_object("medium_clamp", std::move(m), 0.059, {87.f, 77.f, 29.f});
}

// Scissors 96 x 202 x 16 mm, blades towards +y: two halves, the second the first turned half a
// turn about y (so the blades cross at the pivot, one above z = 0 and one below). Metal blades
// with a pivot screw; the handles differ in shade and only the first carries a logo spot, which
// breaks the two-fold symmetry. One texture atlas: the left half for the first, the right half
// for the second.
ObjectModel scissors() {
  const AlignedBox2f region(Vector2f(-8.f, -92.f), Vector2f(50.f, 114.f));
  auto texture = mesh_build::paint_texture(320, 512, [&](const Vector2f& uv) {
    const int which = uv.x() < 0.5f ? 0 : 1;
    const Vector2f local(2.f * uv.x() - static_cast<float>(which), uv.y());
    return scissors_color(which, region.min() + local.cwiseProduct(region.sizes()));
  });
  Mesh first = scissors_half();
  Mesh second = first;
  mesh_build::planar_uvs(&first, region, AlignedBox2f(Vector2f(0, 0), Vector2f(0.5f, 1)), texture);
  mesh_build::planar_uvs(&second, region, AlignedBox2f(Vector2f(0.5f, 0), Vector2f(1, 1)), texture);
  transform(&second, Eigen::AngleAxisf(kPiF, Vector3f::UnitY()).toRotationMatrix(),
            Vector3f::Zero());
  append(&first, second);
  return finish_object("scissors", std::move(first), 0.082, {96.f, 202.f, 16.f});
}

}  // namespace reorient::procedural
