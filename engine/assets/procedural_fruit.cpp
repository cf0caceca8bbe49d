// Peach and pear: deformed bodies of revolution with smooth, one-sided colour (blush) so that
// their orientation shows even where the shape is nearly symmetric.
#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/assets/mesh_builders.h"
#include "engine/assets/procedural_objects.h"
#include "engine/core/numbers.h"
#include "engine/core/rng.h"
#include "engine/geometry/so3.h"

namespace reorient::procedural {
namespace {

using Eigen::Vector2f;
using Eigen::Vector3f;
using mesh_build::mix;
using mesh_build::rgb255;
using mesh_build::smoothstep;

// A plane wave on the unit sphere: amplitude * cos(frequency * <d, axis> + phase).
struct Wave {
  Vector3f axis;
  float frequency, amplitude, phase;
  float operator()(const Vector3f& d) const {
    return amplitude * std::cos(frequency * d.dot(axis) + phase);
  }
};

std::vector<Wave> random_waves(Rng& rng, int n, float f_lo, float f_hi, float a_lo, float a_hi) {
  std::vector<Wave> waves;
  for (int i = 0; i < n; ++i) {
    Wave w;
    w.axis = so3::random_axis(rng).cast<float>();
    w.frequency = static_cast<float>(rng.uniform(f_lo, f_hi));
    w.amplitude = static_cast<float>(rng.uniform(a_lo, a_hi));
    w.phase = static_cast<float>(rng.uniform(0.0, 2.0 * kPiF));
    waves.push_back(w);
  }
  return waves;
}

float sum_waves(const std::vector<Wave>& waves, const Vector3f& d) {
  float s = 0.f;
  for (const Wave& w : waves) s += w(d);
  return s;
}

// Peach suture: 1 on the meridian at +y, fading over ~3 mm to either side and towards the
// bottom, for a unit direction d.
float suture(const Vector3f& d, float radius) {
  const float dphi = std::remainder(std::atan2(d.y(), d.x()) - kPiF / 2.f, 2.f * kPiF);
  const float dist = radius * std::abs(dphi) * std::hypot(d.x(), d.y());
  return std::exp(-(dist / 3.f) * (dist / 3.f)) * smoothstep(-0.95f, -0.45f, d.z());
}

}  // namespace

// A 59 mm peach: a slightly irregular sphere with a suture groove on the +y side and a stem
// cavity on top; red blush towards +x, yellow towards -x, a brown stem spot at the top.
ObjectModel peach() {
  constexpr float kR = 29.5f;
  Rng rng(0x70eac4u);
  const std::vector<Wave> shape = random_waves(rng, 5, 1.2f, 2.6f, 0.006f, 0.014f);
  const std::vector<Wave> mottle = random_waves(rng, 4, 4.f, 7.f, 0.15f, 0.3f);
  Mesh m = mesh_build::ellipsoid({kR, kR, 28.6f}, 64, 144);
  mesh_build::deform(&m, [&](const Vector3f& v) {
    const Vector3f d = v.normalized();
    const float alpha = std::acos(std::clamp(d.z(), -1.f, 1.f));  // from the top
    const float cavity = 3.f * std::exp(-(alpha / 0.2f) * (alpha / 0.2f));
    const float tip = 0.8f * std::exp(-((kPiF - alpha) / 0.12f) * ((kPiF - alpha) / 0.12f));
    const float groove = 1.4f * suture(d, kR);
    return Vector3f(v * (1.f + sum_waves(shape, d)) + d * (tip - groove - cavity));
  });
  const Vector3f blush_dir = Vector3f(1.f, -0.25f, 0.3f).normalized();
  const Vector3f warm_yellow = rgb255(246, 202, 82), orange = rgb255(240, 148, 48);
  const Vector3f red = rgb255(198, 44, 40), deep_red = rgb255(150, 24, 36);
  const Vector3f brown = rgb255(95, 62, 30);
  mesh_build::paint_vertices(&m, [&](const Vector3f& p) {
    const Vector3f d = p.normalized();
    const float t = d.dot(blush_dir);
    const Vector3f base = mix(warm_yellow, orange, smoothstep(-0.9f, 0.2f, t));
    const Vector3f blush = mix(red, deep_red, smoothstep(0.5f, 0.95f, t));
    Vector3f c = mix(base, blush, smoothstep(-0.45f, 0.55f, t + 0.4f * sum_waves(mottle, d)));
    c *= 1.f - 0.18f * suture(d, kR);
    const float alpha = std::acos(std::clamp(d.z(), -1.f, 1.f));
    return mix(c, brown, smoothstep(0.17f, 0.09f, alpha));
  });
  return finish_object("peach", std::move(m), 0.033, {59.f, 59.f, 57.f});
}

// A pear 66 mm across and 104 mm tall with its stem: a body of revolution with a bulbous
// bottom and a narrow neck that leans towards +x; green-yellow with a reddish blush
// on the +x side, lenticel speckles, a brown calyx at the bottom and a brown stem.
ObjectModel pear() {
  // Outline (r, z) from the bottom pole to the top pole, through a Catmull-Rom spline whose
  // end tangents are horizontal (phantom points mirrored across the axis).
  const std::vector<Vector2f> ctrl{
      {-14.f, 1.5f}, {0.f, 0.f},    {14.f, 1.5f},  {24.f, 5.5f},  {30.5f, 12.f}, {33.f, 22.f},
      {32.5f, 32.f}, {29.5f, 42.f}, {24.5f, 51.f}, {19.5f, 59.f}, {16.5f, 67.f}, {15.f, 75.f},
      {13.5f, 82.f}, {10.5f, 88.f}, {5.5f, 91.5f}, {0.f, 92.5f},  {-5.5f, 91.5f}};
  constexpr float kTop = 92.5f;
  std::vector<Vector2f> dense;
  for (std::size_t i = 1; i + 2 < ctrl.size(); ++i) {
    const Vector2f &p0 = ctrl[i - 1], &p1 = ctrl[i], &p2 = ctrl[i + 1], &p3 = ctrl[i + 2];
    for (int k = 0; k < 24; ++k) {
      const float t = static_cast<float>(k) / 24.f, t2 = t * t, t3 = t2 * t;
      dense.push_back(0.5f *
                      (2.f * p1 + (p2 - p0) * t + (2.f * p0 - 5.f * p1 + 4.f * p2 - p3) * t2 +
                       (3.f * p1 - p0 - 3.f * p2 + p3) * t3));
    }
  }
  dense.push_back(ctrl[ctrl.size() - 2]);
  // Resampled to equal arc lengths.
  constexpr int kProfile = 84;
  std::vector<float> length{0.f};
  for (std::size_t i = 1; i < dense.size(); ++i)
    length.push_back(length.back() + (dense[i] - dense[i - 1]).norm());
  mesh_build::Profile profile{{0.f, 0.f}};
  for (std::size_t j = 1, i = 1; j < kProfile; ++j) {
    const float s = length.back() * static_cast<float>(j) / kProfile;
    while (length[i] < s) ++i;
    const float t = (s - length[i - 1]) / (length[i] - length[i - 1]);
    profile.push_back(dense[i - 1] + t * (dense[i] - dense[i - 1]));
  }
  profile.emplace_back(0.f, kTop);
  Mesh body = mesh_build::revolve(profile, 96);
  auto lean = [](float z) { return 3.5f * std::pow(smoothstep(35.f, kTop, z), 2.f); };
  mesh_build::deform(&body, [&](const Vector3f& v) {
    const float r = v.head<2>().norm();
    const float dimple = 1.5f * std::exp(-(r / 3.5f) * (r / 3.5f)) * smoothstep(10.f, 4.f, v.z());
    return Vector3f(v.x() + lean(v.z()), v.y(), v.z() + dimple);
  });

  Rng rng(0x9ea7u);
  const Vector2f blush_dir(std::cos(0.45f), std::sin(0.45f));
  const Vector3f yellow = rgb255(208, 196, 72), green = rgb255(140, 178, 55);
  const Vector3f blush = rgb255(186, 74, 44), speckle = rgb255(112, 100, 46);
  const Vector3f calyx = rgb255(82, 60, 34);
  mesh_build::paint_vertices(&body, [&](const Vector3f& p) {
    const Vector2f axial(p.x() - lean(p.z()), p.y());
    const float r = axial.norm();
    const float t = r > 0.f ? axial.dot(blush_dir) / r : 0.f;
    Vector3f c = mix(yellow, green, smoothstep(15.f, 80.f, p.z()));
    c = mix(c, blush,
            0.75f * smoothstep(0.f, 0.9f, t) * smoothstep(8.f, 35.f, p.z()) *
                smoothstep(88.f, 55.f, p.z()));
    if (rng.uniform() < 0.05) c = mix(c, speckle, 0.45f);
    if (p.z() < 6.f) c = mix(c, calyx, smoothstep(5.f, 2.f, r));
    return c;
  });

  Mesh stem = mesh_build::capsule(1.5f, 0.f, 13.f, 4, 12);
  const float tilt = 15.f * kPiF / 180.f;
  transform(&stem, Eigen::AngleAxisf(tilt, Vector3f::UnitY()).toRotationMatrix(),
            Vector3f(lean(kTop), 0.f, kTop - 2.f));
  mesh_build::paint_vertices(&stem, [&](const Vector3f&) { return rgb255(105, 72, 38); });
  append(&body, stem);
  return finish_object("pear", std::move(body), 0.049, {66.f, 66.f, 104.f});
}

}  // namespace reorient::procedural
