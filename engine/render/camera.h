// Pinhole cameras and the paper's three-camera rig.
//
// Frames and conventions (used by every file of engine/render):
//  * World: z up, metres. The in-hand object sits at the rig target, (0, 0, 0.5) by default
//    (the simulator places the palm-up hand so that the object rests there; CameraRigConfig
//    exposes the target so it can follow the simulator).
//  * Camera frame: OpenCV's -- x right, y down, z forward (optical axis), metres.
//  * Image: row 0 at the top, pixel (u, v) = (column, row) covers [u, u+1) x [v, v+1); its centre
//    (u + 0.5, v + 0.5) is where the rasteriser samples and where back-projection casts its ray.
//  * Pinhole: u = fx * x / z + cx, v = fy * y / z + cy. Square pixels, principal point at the
//    image centre, fy from the vertical field of view.
//  * Metric depth is the camera-frame z of the surface point (distance along the optical axis,
//    not along the ray), float32 metres; 0 where nothing was hit.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "engine/core/config.h"

namespace reorient::render {

struct Intrinsics {
  int width = 128;
  int height = 128;
  float fx = 0, fy = 0, cx = 0, cy = 0;

  /// Square pixels, principal point at the centre, vertical field of view `fov_y_deg`.
  /// Throws std::invalid_argument for a non-positive size or a fov outside (0, 180).
  static Intrinsics from_fov(int width, int height, double fov_y_deg);
};

struct Camera {
  Intrinsics intrinsics;
  /// Camera frame (OpenCV axes) -> world.
  Eigen::Isometry3f world_from_camera = Eigen::Isometry3f::Identity();
  float near_m = 0.05f;  ///< clip planes (m)
  float far_m = 5.0f;

  /// A camera at `eye` looking at `target`; `up` (world) points up in the image where possible
  /// (when it is parallel to the view direction another axis is used). Throws
  /// std::invalid_argument when eye == target.
  static Camera look_at(const Intrinsics& k, const Eigen::Vector3f& eye,
                        const Eigen::Vector3f& target,
                        const Eigen::Vector3f& up = Eigen::Vector3f::UnitZ());

  Eigen::Vector3f position() const { return world_from_camera.translation(); }
  /// World -> camera frame (OpenCV axes), as a 4x4 matrix.
  Eigen::Matrix4f view_matrix() const;
  /// Camera frame -> GL clip space such that image row v lands on framebuffer row v (so a
  /// glReadPixels buffer is already top row first) and clip z spans [near, far].
  Eigen::Matrix4f projection_matrix() const;

  /// Camera-frame point at pixel (u, v)'s centre with metric depth `depth`.
  Eigen::Vector3f unproject(int u, int v, float depth) const;
  /// World point at pixel (u, v)'s centre with metric depth `depth`.
  Eigen::Vector3f back_project(int u, int v, float depth) const {
    return world_from_camera * unproject(u, v, depth);
  }
  /// Pixel coordinates (continuous, u right, v down) and depth of a world point.
  Eigen::Vector3f project(const Eigen::Vector3f& world) const;
};

/// One camera of the rig: its position relative to the rig target.
struct RigCameraConfig {
  std::string name;
  std::array<double, 3> offset{0, 0, 0};

  template <class V>
  void visit(V& v) {
    v("name", name, "camera name (snapshot and log label)", Rule().non_empty());
    v("offset", offset, "position relative to the rig target (m, world axes, z up)");
  }
};

/// The three 128x128 RGB-D cameras of the paper: front-left, front-right and top-rear of the
/// hand, all looking at the in-hand position. "Front" is +x, "left" +y, "top" +z in world axes
/// (the side a person facing the palm-up hand stands on is the front).
struct CameraRigConfig {
  int width = 128;
  int height = 128;
  double fov_y_deg = 42.0;
  std::array<double, 3> target{0.0, 0.0, 0.5};
  double near_m = 0.05;
  double far_m = 3.0;
  std::vector<RigCameraConfig> cameras = {
      {"front_left", {0.30, 0.25, 0.15}},
      {"front_right", {0.30, -0.25, 0.15}},
      {"top_rear", {-0.20, 0.0, 0.35}},
  };

  template <class V>
  void visit(V& v) {
    v("width", width, "image width (pixels)", Rule().ge(1).le(4096));
    v("height", height, "image height (pixels)", Rule().ge(1).le(4096));
    v("fov_y_deg", fov_y_deg, "vertical field of view (degrees)", Rule().gt(0).lt(180));
    v("target", target, "world point every camera looks at: the in-hand object position (m)");
    v("near_m", near_m, "near clip plane (m)", Rule().gt(0));
    v("far_m", far_m, "far clip plane (m)", Rule().gt(0));
    v("cameras", cameras, "camera positions relative to the target", Rule().non_empty());
  }
  void validate(const std::string& path) const;
};

/// The rig's cameras, looking at the target with world +z up.
std::vector<Camera> make_rig(const CameraRigConfig& rig);

}  // namespace reorient::render
