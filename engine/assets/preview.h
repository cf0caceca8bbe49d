// A quick picture of a coloured point cloud for people: shaded point splats with a z-buffer,
// seen by a fixed oblique orthographic camera (z up), on a light background, with a small axis
// triad showing the object frame.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "engine/geometry/point_cloud.h"
#include "engine/geometry/so3.h"

namespace reorient {

struct PreviewOptions {
  int size = 480;                           ///< the image is size x size pixels
  std::string caption;                      ///< at the top left; '\n' starts a new line
  so3::Quat frame = so3::Quat::Identity();  ///< orientation of the object frame (the triad)
};

/// The camera looks at the cloud's centroid from azimuth -55 deg, elevation 25 deg; the cloud
/// fills about 80 % of the image whatever its scale. Returns an 8-bit BGR image. An empty cloud
/// gives the background and the triad.
cv::Mat render_preview(const PointCloud& cloud, const PreviewOptions& options);

}  // namespace reorient
