// Figures as PNG, drawn with OpenCV: axes with ticks and labels, a title, a legend, line and
// scatter series with optional error bars, and heat maps with a colour bar. Readable by a
// person; the same data always goes out as JSON too (the dashboard draws it interactively).
//
// Example:
//   plot::Figure fig;
//   fig.title = "calibration";  fig.xlabel = "geodesic angle (rad)";  fig.ylabel = "latent distance";
//   fig.series.push_back({"pear", xs, ys, yerr});
//   plot::write_png(plot::render(fig), "artifacts/calibration.png");
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace reorient::plot {

struct Series {
  std::string name;
  std::vector<double> x, y;
  std::vector<double> yerr;  ///< empty, or +- half-widths drawn as error bars
  enum class Style { kLine, kPoints, kLinePoints } style = Style::kLinePoints;
  std::optional<std::array<int, 3>> rgb;  ///< colour; default from a qualitative palette
  int marker = 0;  ///< 0 circle, 1 square, 2 triangle, 3 cross (for points)
};

struct Figure {
  std::string title, xlabel, ylabel;
  std::vector<Series> series;
  std::optional<std::array<double, 2>> xlim, ylim;  ///< default: data range with margins
  bool diagonal = false;  ///< draw y = x (dashed), e.g. for calibration
  int width = 800, height = 560;
};

/// Renders the figure (BGR image). Empty series are skipped; an all-empty figure still draws axes.
cv::Mat render(const Figure& figure);
/// Where render() puts the legend (empty when no series has a name): the corner of the plot
/// area whose box covers the fewest data points and line samples, top-left on a tie.
cv::Rect legend_box(const Figure& figure);

struct HeatMap {
  std::string title, xlabel, ylabel, colorbar_label;
  std::vector<double> x, y;             ///< cell centres (columns, rows)
  std::vector<std::vector<double>> z;   ///< z[row][col], rows along y
  int width = 720, height = 600;
};
/// Heat map with a colour bar: blue = low, red = high (a perceptual blue-white-red ramp).
cv::Mat render(const HeatMap& map);

/// The i-th colour of the palette as RGB.
std::array<int, 3> palette(int i);

/// Blue (t = 0) -> white (0.5) -> red (1) as RGB.
std::array<int, 3> diverging(double t);

/// "Nice" tick positions covering [lo, hi] (about `target` of them).
std::vector<double> ticks(double lo, double hi, int target = 6);

/// Writes a PNG atomically. Throws std::runtime_error naming the path on failure.
void write_png(const cv::Mat& image, const std::filesystem::path& path);
/// PNG bytes of an image (for snapshots).
std::string encode_png(const cv::Mat& image);

}  // namespace reorient::plot
