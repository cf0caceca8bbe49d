#include "engine/render/frames.h"

#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

namespace reorient::render {

Camera viewer_camera(const ViewerConfig& viewer, const std::array<double, 3>& target) {
  const Eigen::Vector3f t(target[0], target[1], target[2]);
  const Eigen::Vector3f eye =
      t + Eigen::Vector3f(viewer.offset[0], viewer.offset[1], viewer.offset[2]);
  Camera c =
      Camera::look_at(Intrinsics::from_fov(viewer.width, viewer.height, viewer.fov_y_deg), eye, t);
  c.near_m = 0.02f;
  c.far_m = 10.f;
  return c;
}

std::string encode_frame(const cv::Mat& bgr, FrameFormat format, int jpeg_quality) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::runtime_error("encode_frame: expected a non-empty 8-bit BGR image");
  std::vector<uchar> buf;
  std::vector<int> params;
  if (format == FrameFormat::kJpeg) params = {cv::IMWRITE_JPEG_QUALITY, jpeg_quality};
  const bool ok = cv::imencode(format == FrameFormat::kPng ? ".png" : ".jpg", bgr, buf, params);
  if (!ok) throw std::runtime_error("encode_frame: OpenCV could not encode the frame");
  return std::string(buf.begin(), buf.end());
}

Snapshot frame_snapshot(Renderer* renderer, const Camera& camera, const SceneInstances& scene,
                        const std::string& name, std::int64_t step, FrameFormat format,
                        int jpeg_quality) {
  Snapshot s;
  s.kind = Snapshot::Kind::kFrame;
  s.name = name;
  s.step = step;
  s.mime = format == FrameFormat::kPng ? "image/png" : "image/jpeg";
  s.bytes = encode_frame(renderer->render_frame(camera, scene), format, jpeg_quality);
  return s;
}

FrameFormat parse_frame_format(const std::string& s) {
  if (auto f = find_enum<FrameFormat>(s)) return *f;
  if (s == "jpg") return FrameFormat::kJpeg;
  throw std::invalid_argument("frame format must be one of [" + enum_name_join<FrameFormat>() +
                              "], got \"" + s + "\"");
}

}  // namespace reorient::render
