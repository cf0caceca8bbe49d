// PNG figures of the diagnostics (OpenCV, through engine/plot where it fits): heat maps with
// colour bars for the sweeps, line plots with error bars for the axis-delta cosines, a scatter
// with fits for the calibration, a 2-D scatter coloured by angle with one marker per axis for
// t-SNE, and orthographic point splats for the symmetry cases.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "engine/diagnostics/rotation_diagnostics.h"
#include "engine/geometry/point_cloud.h"

namespace reorient::diagnostics {

/// Three heat maps side by side (X-Y, Y-Z, Z-X), blue = low distance, red = high.
cv::Mat sweep_figure(const SweepResult& result, const std::string& label);

/// Two panels: cross-axis cosines at the same angle and same-axis cosines between adjacent
/// angles (mean ± std over the resamplings).
cv::Mat axis_cosine_figure(const AxisCosineResult& result, const std::string& label);

/// Latent distance vs geodesic angle: the pairs as points, the linear fit as a line, one colour
/// per object; the legend gives R², Pearson and Spearman.
cv::Mat calibration_figure(const std::vector<CalibrationResult>& results, const std::string& label);

/// A 2-D scatter of `y` (n, 2): colour = `value` on a blue-white-red ramp over [lo, hi] (with a
/// colour bar labelled `value_label`), marker = `group` (0 circle, 1 square, 2 triangle, 3
/// cross) named by `group_names` in the legend.
cv::Mat colored_scatter(const Eigen::MatrixXd& y, const std::vector<double>& value,
                        const std::vector<int>& group, const std::vector<std::string>& group_names,
                        double lo, double hi, const std::string& title,
                        const std::string& value_label);

/// A vertical colour bar (blue-white-red over [lo, hi]) with ticks, as its own image.
cv::Mat colorbar(int height, double lo, double hi, const std::string& label);

struct SplatLayer {
  const PointCloud* cloud = nullptr;
  bool use_rgb = true;            ///< the cloud's colours, or `tint`
  cv::Scalar tint = {0, 0, 0};    ///< BGR
};

/// Orthographic splat of the layers (drawn far to near, all together), seen from a fixed
/// oblique camera (azimuth 35°, elevation 25° about the object-frame origin); `extent` (m) is
/// the half-width of the view. A caption is written at the top.
cv::Mat splat(const std::vector<SplatLayer>& layers, double extent, const std::string& caption,
              int size = 320);

/// Reference, cloud rotated by pair rotation 1, by rotation 2 (RGB), then an overlay (reference
/// grey, 1 red, 2 blue) in one row.
cv::Mat symmetry_figure(const ObjectModel& object, const SymmetryPair& pair, int num_points,
                        std::uint64_t seed);

/// Side-by-side images with white padding to the tallest.
cv::Mat hconcat_padded(const std::vector<cv::Mat>& images);

}  // namespace reorient::diagnostics
