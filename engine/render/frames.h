// Frames for people: a viewer camera rendering the scene lit at e.g. 480x360, encoded PNG or
// JPEG with OpenCV, published as a Snapshot of kind kFrame (the server serves the latest one at
// GET /api/jobs/{id}/frames/latest).
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "engine/core/config.h"
#include "engine/core/run_context.h"
#include "engine/render/renderer.h"

namespace reorient::render {

enum class FrameFormat { kPng, kJpeg };
REORIENT_ENUM_NAMES(FrameFormat, {FrameFormat::kPng, "png"}, {FrameFormat::kJpeg, "jpeg"})

struct ViewerConfig {
  int width = 480;
  int height = 360;
  double fov_y_deg = 40.0;
  std::array<double, 3> offset{0.45, 0.30, 0.25};  ///< from the rig target (m)
  FrameFormat format = FrameFormat::kJpeg;
  int jpeg_quality = 85;

  template <class V>
  void visit(V& v) {
    v("width", width, "frame width (pixels)", Rule().ge(16).le(4096));
    v("height", height, "frame height (pixels)", Rule().ge(16).le(4096));
    v("fov_y_deg", fov_y_deg, "vertical field of view (degrees)", Rule().gt(0).lt(180));
    v("offset", offset, "viewer position relative to the rig target (m)");
    v("format", format, "frame encoding");
    v("jpeg_quality", jpeg_quality, "JPEG quality", Rule().ge(1).le(100));
  }
};

/// The viewer camera looking at `target` from `target + offset`.
Camera viewer_camera(const ViewerConfig& viewer, const std::array<double, 3>& target);

/// PNG or JPEG bytes of a BGR image. Throws std::runtime_error when encoding fails.
std::string encode_frame(const cv::Mat& bgr, FrameFormat format, int jpeg_quality = 85);

/// Renders, encodes and wraps a frame as a kFrame snapshot named `name`.
Snapshot frame_snapshot(Renderer* renderer, const Camera& camera, const SceneInstances& scene,
                        const std::string& name, std::int64_t step, FrameFormat format,
                        int jpeg_quality = 85);

/// "png" | "jpeg" (the enum's names) or "jpg"; throws std::invalid_argument otherwise.
FrameFormat parse_frame_format(const std::string& s);

}  // namespace reorient::render
