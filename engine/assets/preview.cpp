#include "engine/assets/preview.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

#include "engine/core/numbers.h"

namespace reorient {
namespace {

// The fixed camera: view direction (into the scene), right and up, all unit vectors.
struct Camera {
  Eigen::Vector3d dir, right, up;
  Camera() {
    const double az = -55.0 * kPi / 180.0, el = 25.0 * kPi / 180.0;
    const Eigen::Vector3d eye(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                              std::sin(el));
    dir = -eye;
    right = dir.cross(Eigen::Vector3d::UnitZ()).normalized();
    up = right.cross(dir);
  }
};

cv::Vec3b to_bgr(const Eigen::Vector3d& rgb) {
  auto byte = [](double v) {
    return static_cast<unsigned char>(std::lround(255.0 * std::clamp(v, 0.0, 1.0)));
  };
  return {byte(rgb.z()), byte(rgb.y()), byte(rgb.x())};
}

void draw_background(cv::Mat* img) {
  for (int row = 0; row < img->rows; ++row) {
    const double t = static_cast<double>(row) / std::max(1, img->rows - 1);
    const cv::Vec3b c = to_bgr(Eigen::Vector3d(0.97 - 0.05 * t, 0.97 - 0.05 * t, 0.96 - 0.04 * t));
    img->row(row).setTo(cv::Scalar(c[0], c[1], c[2]));
  }
}

// Shaded spherical splats, nearest wins per pixel.
void draw_points(const PointCloud& cloud, const Camera& cam, cv::Mat* img) {
  const int size = img->cols;
  const Eigen::Vector3d c = centroid(cloud).cast<double>();
  double extent = 0.0;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    extent = std::max(extent, (cloud.xyz(i).cast<double>() - c).norm());
  const double scale = 0.4 * size / std::max(extent, 1e-9);  // pixels per unit
  const int radius = std::clamp(
      static_cast<int>(std::lround(0.9 * size / std::sqrt(static_cast<double>(cloud.size())))), 1,
      8);
  std::vector<double> depth(cloud.size());
  double near = std::numeric_limits<double>::infinity(), far = -near;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    depth[i] = (cloud.xyz(i).cast<double>() - c).dot(cam.dir);
    near = std::min(near, depth[i]);
    far = std::max(far, depth[i]);
  }
  const Eigen::Vector3d light = Eigen::Vector3d(-0.45, 0.6, 0.66).normalized();  // screen frame
  std::vector<double> zbuf(static_cast<std::size_t>(size) * size,
                           std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = cloud.xyz(i).cast<double>() - c;
    const double sx = 0.5 * size + scale * p.dot(cam.right);
    const double sy = 0.5 * size - scale * p.dot(cam.up);
    const double cue = 1.0 - 0.3 * (far > near ? (depth[i] - near) / (far - near) : 0.0);
    const Eigen::Vector3d rgb = cloud.rgb(i).cast<double>();
    const int x0 = static_cast<int>(std::floor(sx)), y0 = static_cast<int>(std::floor(sy));
    for (int y = std::max(0, y0 - radius); y <= std::min(size - 1, y0 + radius); ++y) {
      for (int x = std::max(0, x0 - radius); x <= std::min(size - 1, x0 + radius); ++x) {
        const double dx = (x + 0.5 - sx) / radius, dy = (y + 0.5 - sy) / radius;
        const double rr = dx * dx + dy * dy;
        if (rr > 1.0) continue;
        const double nz = std::sqrt(1.0 - rr);
        const double d = depth[i] - nz * radius / scale;  // the splat is a small sphere
        double& z = zbuf[static_cast<std::size_t>(y) * size + x];
        if (d >= z) continue;
        z = d;
        const double lambert = std::max(0.0, Eigen::Vector3d(dx, -dy, nz).dot(light));
        img->at<cv::Vec3b>(y, x) = to_bgr(rgb * (cue * (0.6 + 0.4 * lambert)));
      }
    }
  }
}

// The object frame's axes (x red, y green, z blue) from the bottom-left corner, far axes first.
void draw_triad(const so3::Quat& q, const Camera& cam, cv::Mat* img) {
  const int size = img->cols;
  const double len = 0.09 * size;
  const cv::Point2d origin(0.13 * size, 0.87 * size);
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  const std::array<cv::Scalar, 3> colours = {cv::Scalar(40, 40, 210), cv::Scalar(40, 160, 40),
                                             cv::Scalar(200, 90, 30)};
  const char* labels[3] = {"x", "y", "z"};
  std::array<int, 3> order = {0, 1, 2};
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return r.col(a).dot(cam.dir) > r.col(b).dot(cam.dir); });
  const int thick = std::max(1, size / 240);
  const double font = 0.35 + size / 1600.0;
  cv::circle(*img, origin, thick + 1, cv::Scalar(60, 60, 60), cv::FILLED, cv::LINE_AA);
  for (int a : order) {
    const Eigen::Vector3d axis = r.col(a);
    const cv::Point2d tip =
        origin + cv::Point2d(len * axis.dot(cam.right), -len * axis.dot(cam.up));
    cv::arrowedLine(*img, origin, tip, colours[a], thick, cv::LINE_AA, 0, 0.2);
    const cv::Point2d dir = tip - origin;
    const double n = std::max(1e-9, std::hypot(dir.x, dir.y));
    const cv::Point2d at = tip + cv::Point2d(8.0 * dir.x / n - 4.0, 8.0 * dir.y / n + 4.0);
    cv::putText(*img, labels[a], at, cv::FONT_HERSHEY_SIMPLEX, font, colours[a], thick,
                cv::LINE_AA);
  }
}

}  // namespace

cv::Mat render_preview(const PointCloud& cloud, const PreviewOptions& options) {
  if (options.size < 16) throw std::invalid_argument("render_preview: size must be >= 16");
  cv::Mat img(options.size, options.size, CV_8UC3);
  draw_background(&img);
  const Camera cam;
  if (!cloud.empty()) draw_points(cloud, cam, &img);
  draw_triad(options.frame, cam, &img);
  // The caption, one line per '\n'.
  const double font = 0.35 + options.size / 1600.0;
  const int line_height = static_cast<int>(std::lround(26 * font));
  std::size_t start = 0;
  for (int line = 1; start < options.caption.size(); ++line) {
    std::size_t end = options.caption.find('\n', start);
    if (end == std::string::npos) end = options.caption.size();
    cv::putText(img, options.caption.substr(start, end - start),
                cv::Point(8, 6 + line * line_height), cv::FONT_HERSHEY_SIMPLEX, font,
                cv::Scalar(70, 70, 70), std::max(1, options.size / 480), cv::LINE_AA);
    start = end + 1;
  }
  return img;
}

}  // namespace reorient
