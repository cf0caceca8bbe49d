#include "engine/diagnostics/figures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "engine/core/numbers.h"
#include "engine/core/rng.h"
#include "engine/geometry/mesh.h"
#include "engine/plot/plot.h"

namespace reorient::diagnostics {
namespace {

const cv::Scalar kInk(40, 40, 40), kWhite(255, 255, 255);

cv::Scalar bgr(const std::array<int, 3>& rgb) { return cv::Scalar(rgb[2], rgb[1], rgb[0]); }

void put(cv::Mat& img, const std::string& s, cv::Point at, double scale, bool centre = false) {
  int base = 0;
  const cv::Size sz = cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base);
  if (centre) at.x -= sz.width / 2;
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, kInk, 1, cv::LINE_AA);
}

plot::Series series(std::string name, std::vector<double> x, std::vector<double> y,
                    std::vector<double> yerr) {
  plot::Series s;
  s.name = std::move(name);
  s.x = std::move(x);
  s.y = std::move(y);
  s.yerr = std::move(yerr);
  return s;
}

std::string fmt3(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

}  // namespace

cv::Mat hconcat_padded(const std::vector<cv::Mat>& images) {
  int h = 0;
  for (const auto& m : images) h = std::max(h, m.rows);
  std::vector<cv::Mat> padded;
  for (const auto& m : images) {
    cv::Mat p;
    cv::copyMakeBorder(m, p, 0, h - m.rows, 0, 0, cv::BORDER_CONSTANT, kWhite);
    padded.push_back(p);
  }
  cv::Mat out;
  cv::hconcat(padded, out);
  return out;
}

cv::Mat sweep_figure(const SweepResult& r, const std::string& label) {
  std::vector<cv::Mat> panels;
  for (const auto& s : r.surfaces) {
    plot::HeatMap m;
    const std::string x = axis_name(s.axis_x), y = axis_name(s.axis_y);
    m.title = label + " " + r.object + ": " + x + "-" + y;
    m.xlabel = "rotation about " + x + " (deg)";
    m.ylabel = "rotation about " + y + " (deg)";
    m.colorbar_label = "|z(R) - z(I)|";
    m.x = r.angles_deg;
    m.y = r.angles_deg;
    m.z = s.mean;
    m.width = 600;
    m.height = 520;
    panels.push_back(plot::render(m));
  }
  return hconcat_padded(panels);
}

cv::Mat axis_cosine_figure(const AxisCosineResult& r, const std::string& label) {
  plot::Figure cross, same;
  cross.title = label + " " + r.object + ": cross-axis, same angle";
  cross.xlabel = "rotation angle (deg)";
  cross.ylabel = "cosine of displacements";
  cross.ylim = std::array<double, 2>{-1.05, 1.05};
  same.title = label + " " + r.object + ": same axis, adjacent angles";
  same.xlabel = "rotation angle (deg)";
  same.ylabel = "cosine of displacements";
  same.ylim = std::array<double, 2>{-1.05, 1.05};
  const char* pair_names[3] = {"X vs Y", "Y vs Z", "Z vs X"};
  for (int p = 0; p < 3; ++p) {
    plot::Series s = series(pair_names[p], r.angles_deg, r.cross[p].mean, r.cross[p].std);
    s.marker = p;
    cross.series.push_back(s);
    const std::vector<double> to(r.angles_deg.begin() + std::min<std::size_t>(1, r.angles_deg.size()),
                                 r.angles_deg.end());
    plot::Series a = series(std::string(axis_name(p)) + ": angle vs previous", to,
                            r.same[p].mean, r.same[p].std);
    a.marker = p;
    same.series.push_back(a);
  }
  return hconcat_padded({plot::render(cross), plot::render(same)});
}

cv::Mat calibration_figure(const std::vector<CalibrationResult>& results, const std::string& label) {
  plot::Figure f;
  f.title = label + ": latent distance vs geodesic angle";
  f.xlabel = "geodesic angle (rad)";
  f.ylabel = "latent distance";
  f.xlim = std::array<double, 2>{0, kPi};
  f.width = 900;
  f.height = 620;
  for (std::size_t i = 0; i < results.size(); ++i) {
    const auto& r = results[i];
    const auto colour = plot::palette(static_cast<int>(i));
    plot::Series pts = series("", r.angle, r.distance, {});
    pts.style = plot::Series::Style::kPoints;
    pts.rgb = colour;
    pts.marker = static_cast<int>(i);
    f.series.push_back(pts);
    plot::Series fit = series(r.object + "  R2 " + fmt3(r.fit.r2) + "  pearson " +
                                  fmt3(r.pearson) + "  spearman " + fmt3(r.spearman),
                              {0.0, kPi}, {r.fit.intercept, r.fit.intercept + r.fit.slope * kPi},
                              {});
    fit.style = plot::Series::Style::kLine;
    fit.rgb = colour;
    f.series.push_back(fit);
  }
  return plot::render(f);
}

cv::Mat colorbar(int height, double lo, double hi, const std::string& label) {
  cv::Mat img(height, 110, CV_8UC3, kWhite);
  const cv::Rect bar(12, 45, 20, std::max(10, height - 105));
  if (!(hi > lo)) hi = lo + 1;
  for (int i = 0; i < bar.height; ++i) {
    const double t = 1.0 - static_cast<double>(i) / std::max(1, bar.height - 1);
    cv::line(img, {bar.x, bar.y + i}, {bar.x + bar.width - 1, bar.y + i}, bgr(plot::diverging(t)), 1);
  }
  cv::rectangle(img, bar, kInk, 1);
  const auto t = plot::ticks(lo, hi, 6);
  for (double v : t) {
    const int y = bar.y + bar.height - cvRound((v - lo) / (hi - lo) * bar.height);
    cv::line(img, {bar.x + bar.width, y}, {bar.x + bar.width + 4, y}, kInk, 1);
    char b[32];
    std::snprintf(b, sizeof b, "%g", v);
    put(img, b, {bar.x + bar.width + 7, y + 4}, 0.4);
  }
  put(img, label, {6, 30}, 0.42);
  return img;
}

cv::Mat colored_scatter(const Eigen::MatrixXd& y, const std::vector<double>& value,
                        const std::vector<int>& group, const std::vector<std::string>& group_names,
                        double lo, double hi, const std::string& title,
                        const std::string& value_label) {
  plot::Figure f;
  f.title = title;
  f.xlabel = "t-SNE 1";
  f.ylabel = "t-SNE 2";
  f.width = 760;
  f.height = 640;
  // One unnamed series per point (colour and marker per point); legend-only named series.
  for (Eigen::Index i = 0; i < y.rows(); ++i) {
    plot::Series s = series("", {y(i, 0)}, {y(i, 1)}, {});
    s.style = plot::Series::Style::kPoints;
    const double t = hi > lo ? (value[i] - lo) / (hi - lo) : 0.5;
    s.rgb = plot::diverging(t);
    s.marker = group[i];
    f.series.push_back(s);
  }
  for (std::size_t g = 0; g < group_names.size(); ++g) {
    plot::Series s = series(group_names[g], {}, {}, {});
    s.style = plot::Series::Style::kPoints;
    s.rgb = std::array<int, 3>{60, 60, 60};
    s.marker = static_cast<int>(g);
    f.series.push_back(s);
  }
  return hconcat_padded({plot::render(f), colorbar(f.height, lo, hi, value_label)});
}

cv::Mat splat(const std::vector<SplatLayer>& layers, double extent, const std::string& caption,
              int size) {
  cv::Mat img(size, size, CV_8UC3, kWhite);
  const Eigen::Matrix3d view =
      (Eigen::AngleAxisd(25 * kPi / 180, Eigen::Vector3d::UnitX()) *
       Eigen::AngleAxisd(-35 * kPi / 180, Eigen::Vector3d::UnitY())).toRotationMatrix();
  struct P { double depth; cv::Point at; cv::Scalar colour; };
  std::vector<P> pts;
  const double px_per_m = 0.45 * size / std::max(extent, 1e-6);
  for (const auto& layer : layers) {
    for (std::size_t i = 0; i < layer.cloud->size(); ++i) {
      const Eigen::Vector3d v = view * layer.cloud->xyz(i).cast<double>();
      const auto c = layer.cloud->rgb(i);
      const cv::Scalar colour = layer.use_rgb ? cv::Scalar(255 * c(2), 255 * c(1), 255 * c(0))
                                              : layer.tint;
      pts.push_back({v.z(), cv::Point(cvRound(size / 2 + v.x() * px_per_m),
                                      cvRound(size / 2 + 10 - v.y() * px_per_m)), colour});
    }
  }
  std::stable_sort(pts.begin(), pts.end(), [](const P& a, const P& b) { return a.depth < b.depth; });
  for (const auto& p : pts) {
    cv::circle(img, p.at, 3, p.colour * 0.75, cv::FILLED, cv::LINE_AA);
    cv::circle(img, p.at, 2, p.colour, cv::FILLED, cv::LINE_AA);
  }
  put(img, caption, {size / 2, 20}, 0.5, true);
  cv::rectangle(img, cv::Rect(0, 0, size, size), cv::Scalar(200, 200, 200), 1);
  return img;
}

cv::Mat symmetry_figure(const ObjectModel& object, const SymmetryPair& pair, int num_points,
                        std::uint64_t seed) {
  Rng rng(seed);
  const PointCloud ref = sample_surface(object.mesh, static_cast<std::size_t>(num_points), rng);
  PointCloud a = ref, b = ref;
  rotate(&a, axis_rotation(pair.axis1, pair.deg1));
  rotate(&b, axis_rotation(pair.axis2, pair.deg2));
  double extent = 0;
  for (std::size_t i = 0; i < ref.size(); ++i) extent = std::max<double>(extent, ref.xyz(i).norm());
  char la[32], lb[32];
  std::snprintf(la, sizeof la, "%s%g", axis_name(pair.axis1), pair.deg1);
  std::snprintf(lb, sizeof lb, "%s%g", axis_name(pair.axis2), pair.deg2);
  const cv::Mat overlay =
      splat({{&ref, false, cv::Scalar(170, 170, 170)}, {&a, false, cv::Scalar(40, 40, 215)},
             {&b, false, cv::Scalar(200, 90, 30)}},
            extent, std::string("overlay: ref grey, ") + la + " red, " + lb + " blue");
  cv::Mat row = hconcat_padded({splat({{&ref}}, extent, object.name + " reference"),
                                splat({{&a}}, extent, la), splat({{&b}}, extent, lb), overlay});
  cv::Mat out;
  cv::copyMakeBorder(row, out, 34, 0, 0, 0, cv::BORDER_CONSTANT, kWhite);
  put(out, object.name + ": " + la + " vs " + lb + "  displacement cosine " + fmt3(pair.cosine),
      {out.cols / 2, 24}, 0.6, true);
  return out;
}

}  // namespace reorient::diagnostics
