#include "engine/render/camera.h"

#include <cmath>
#include <stdexcept>

#include "engine/core/numbers.h"

namespace reorient::render {

Intrinsics Intrinsics::from_fov(int width, int height, double fov_y_deg) {
  if (width <= 0 || height <= 0)
    throw std::invalid_argument("Intrinsics: image size must be positive, got " +
                                std::to_string(width) + "x" + std::to_string(height));
  if (!(fov_y_deg > 0 && fov_y_deg < 180))
    throw std::invalid_argument("Intrinsics: fov_y_deg must lie in (0, 180), got " +
                                std::to_string(fov_y_deg));
  Intrinsics k;
  k.width = width;
  k.height = height;
  k.fy = static_cast<float>(0.5 * height / std::tan(0.5 * fov_y_deg * kPi / 180.0));
  k.fx = k.fy;
  k.cx = 0.5f * width;
  k.cy = 0.5f * height;
  return k;
}

Camera Camera::look_at(const Intrinsics& k, const Eigen::Vector3f& eye,
                       const Eigen::Vector3f& target, const Eigen::Vector3f& up) {
  Eigen::Vector3f z = target - eye;
  if (z.norm() < 1e-9f) throw std::invalid_argument("Camera::look_at: eye equals target");
  z.normalize();
  Eigen::Vector3f upv = up;
  if (upv.cross(z).norm() < 1e-6f)
    upv = std::abs(z.x()) < 0.9f ? Eigen::Vector3f::UnitX() : Eigen::Vector3f::UnitY();
  const Eigen::Vector3f x = z.cross(upv).normalized();  // right in the image
  const Eigen::Vector3f y = z.cross(x);                 // down in the image
  Camera c;
  c.intrinsics = k;
  Eigen::Matrix3f R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  c.world_from_camera.linear() = R;
  c.world_from_camera.translation() = eye;
  return c;
}

Eigen::Matrix4f Camera::view_matrix() const { return world_from_camera.inverse().matrix(); }

Eigen::Matrix4f Camera::projection_matrix() const {
  const Intrinsics& k = intrinsics;
  const float w = static_cast<float>(k.width), h = static_cast<float>(k.height);
  const float n = near_m, f = far_m;
  Eigen::Matrix4f p = Eigen::Matrix4f::Zero();
  // x_ndc = 2u/W - 1 and y_ndc = 2v/H - 1 (window row v = image row v), w_clip = z.
  p(0, 0) = 2.f * k.fx / w;
  p(0, 2) = 2.f * k.cx / w - 1.f;
  p(1, 1) = 2.f * k.fy / h;
  p(1, 2) = 2.f * k.cy / h - 1.f;
  p(2, 2) = (f + n) / (f - n);
  p(2, 3) = 2.f * f * n / (n - f);
  p(3, 2) = 1.f;
  return p;
}

Eigen::Vector3f Camera::unproject(int u, int v, float depth) const {
  const Intrinsics& k = intrinsics;
  return {(u + 0.5f - k.cx) * depth / k.fx, (v + 0.5f - k.cy) * depth / k.fy, depth};
}

Eigen::Vector3f Camera::project(const Eigen::Vector3f& world) const {
  const Eigen::Vector3f c = world_from_camera.inverse() * world;
  const Intrinsics& k = intrinsics;
  return {k.fx * c.x() / c.z() + k.cx, k.fy * c.y() / c.z() + k.cy, c.z()};
}

void CameraRigConfig::validate(const std::string& path) const {
  if (!(far_m > near_m)) throw ConfigError(path + ".far_m", "must exceed near_m");
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const auto& o = cameras[i].offset;
    if (o[0] * o[0] + o[1] * o[1] + o[2] * o[2] < near_m * near_m)
      throw ConfigError(path + ".cameras[" + std::to_string(i) + "].offset",
                        "camera is closer to the target than near_m");
  }
}

std::vector<Camera> make_rig(const CameraRigConfig& rig) {
  const Intrinsics k = Intrinsics::from_fov(rig.width, rig.height, rig.fov_y_deg);
  const Eigen::Vector3f target(rig.target[0], rig.target[1], rig.target[2]);
  std::vector<Camera> out;
  for (const auto& c : rig.cameras) {
    const Eigen::Vector3f eye = target + Eigen::Vector3f(c.offset[0], c.offset[1], c.offset[2]);
    Camera cam = Camera::look_at(k, eye, target);
    cam.near_m = static_cast<float>(rig.near_m);
    cam.far_m = static_cast<float>(rig.far_m);
    out.push_back(cam);
  }
  return out;
}

}  // namespace reorient::render
