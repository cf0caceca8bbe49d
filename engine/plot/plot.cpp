#include "engine/plot/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/fs.h"

namespace reorient::plot {
namespace {

const cv::Scalar kInk(40, 40, 40), kGrid(225, 225, 225), kWhite(255, 255, 255);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

cv::Scalar bgr(const std::array<int, 3>& rgb) { return cv::Scalar(rgb[2], rgb[1], rgb[0]); }

std::string fmt(double v, double step) {
  char buf[32];
  const int decimals = step >= 1 ? 0 : std::min(6, static_cast<int>(std::ceil(-std::log10(step))));
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale, int align_x = 0,
          int align_y = 0, cv::Scalar color = kInk) {
  int base = 0;
  const cv::Size sz = cv::getTextSize(s, kFont, scale, 1, &base);
  at.x -= align_x == 1 ? sz.width / 2 : align_x == 2 ? sz.width : 0;
  at.y += align_y == 1 ? sz.height / 2 : align_y == 2 ? sz.height : 0;
  cv::putText(img, s, at, kFont, scale, color, 1, cv::LINE_AA);
}

void vertical_text(cv::Mat& img, const std::string& s, cv::Point centre, double scale) {
  int base = 0;
  const cv::Size sz = cv::getTextSize(s, kFont, scale, 1, &base);
  cv::Mat tmp(sz.height + base + 4, sz.width + 4, img.type(), kWhite);
  cv::putText(tmp, s, cv::Point(2, sz.height + 2), kFont, scale, kInk, 1, cv::LINE_AA);
  cv::Mat rot;
  cv::rotate(tmp, rot, cv::ROTATE_90_COUNTERCLOCKWISE);
  const cv::Rect r(centre.x - rot.cols / 2, centre.y - rot.rows / 2, rot.cols, rot.rows);
  const cv::Rect clip = r & cv::Rect(0, 0, img.cols, img.rows);
  if (clip.area() > 0) rot(cv::Rect(clip.x - r.x, clip.y - r.y, clip.width, clip.height)).copyTo(img(clip));
}

void marker(cv::Mat& img, cv::Point p, int kind, cv::Scalar c) {
  switch (kind % 4) {
    case 0: cv::circle(img, p, 3, c, cv::FILLED, cv::LINE_AA); break;
    case 1: cv::rectangle(img, p - cv::Point(3, 3), p + cv::Point(3, 3), c, cv::FILLED); break;
    case 2: {
      std::vector<cv::Point> tri = {p + cv::Point(0, -4), p + cv::Point(4, 3), p + cv::Point(-4, 3)};
      cv::fillConvexPoly(img, tri, c, cv::LINE_AA);
      break;
    }
    default:
      cv::line(img, p - cv::Point(3, 3), p + cv::Point(3, 3), c, 2, cv::LINE_AA);
      cv::line(img, p + cv::Point(-3, 3), p + cv::Point(3, -3), c, 2, cv::LINE_AA);
  }
}

std::array<double, 2> range_of(const std::vector<Series>& s, bool x_axis) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& ser : s) {
    const auto& v = x_axis ? ser.x : ser.y;
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i])) continue;
      const double e = (!x_axis && i < ser.yerr.size() && std::isfinite(ser.yerr[i])) ? ser.yerr[i] : 0;
      lo = std::min(lo, v[i] - e);
      hi = std::max(hi, v[i] + e);
    }
  }
  if (!std::isfinite(lo)) return {0, 1};
  if (hi - lo < 1e-12) return {lo - 0.5, hi + 0.5};
  const double m = 0.04 * (hi - lo);
  return {lo - m, hi + m};
}

}  // namespace

std::array<int, 3> palette(int i) {
  static const std::array<int, 3> kColors[] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44},
                                              {214, 39, 40},  {148, 103, 189}, {140, 86, 75},
                                              {227, 119, 194}, {127, 127, 127}, {188, 189, 34},
                                              {23, 190, 207}};
  return kColors[((i % 10) + 10) % 10];
}

std::array<int, 3> diverging(double t) {
  t = std::clamp(std::isfinite(t) ? t : 0.5, 0.0, 1.0);
  const std::array<double, 3> blue = {33, 102, 172}, white = {247, 247, 247}, red = {178, 24, 43};
  std::array<int, 3> out;
  for (int k = 0; k < 3; ++k) {
    const double v = t < 0.5 ? blue[k] + (white[k] - blue[k]) * (t / 0.5)
                             : white[k] + (red[k] - white[k]) * ((t - 0.5) / 0.5);
    out[k] = static_cast<int>(std::lround(v));
  }
  return out;
}

std::vector<double> ticks(double lo, double hi, int target) {
  std::vector<double> out;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return {lo};
  // The "nice" step (1, 2, 2.5, 5 x 10^k) whose tick count is closest to the target.
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag, best = std::numeric_limits<double>::infinity();
  for (double m : {0.5, 1.0, 2.0, 2.5, 5.0, 10.0}) {
    const double st = m * mag;
    const double count = std::floor(hi / st + 1e-9) - std::ceil(lo / st - 1e-9) + 1;
    if (std::abs(count - target) < best) best = std::abs(count - target), step = st;
  }
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step)
    out.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  return out;
}

namespace {

/// Where a figure's data lands: the plot area and the data ranges it shows.
struct Layout {
  cv::Rect area;
  std::array<double, 2> xr, yr;
  double px(double x) const { return area.x + (x - xr[0]) / (xr[1] - xr[0]) * area.width; }
  double py(double y) const {
    return area.y + area.height - (y - yr[0]) / (yr[1] - yr[0]) * area.height;
  }
  cv::Point pt(double x, double y) const { return {cvRound(px(x)), cvRound(py(y))}; }
};

Layout layout_of(const Figure& f) {
  const int left = 80, right = 20, top = f.title.empty() ? 20 : 45, bottom = 60;
  return {cv::Rect(left, top, f.width - left - right, f.height - top - bottom),
          f.xlim ? *f.xlim : range_of(f.series, true), f.ylim ? *f.ylim : range_of(f.series, false)};
}

constexpr double kLegendFont = 0.42;

/// Data drawn inside `box`: every point, and 8 samples along each line segment.
int data_inside(const Figure& f, const Layout& l, const cv::Rect& box) {
  int n = 0;
  for (const auto& s : f.series) {
    const std::size_t m = std::min(s.x.size(), s.y.size());
    for (std::size_t i = 0; i < m; ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      n += box.contains(l.pt(s.x[i], s.y[i]));
      if (s.style == Series::Style::kPoints || i + 1 >= m || !std::isfinite(s.x[i + 1]) ||
          !std::isfinite(s.y[i + 1]))
        continue;
      for (int k = 1; k < 8; ++k) {
        const double t = k / 8.0;
        n += box.contains(l.pt(s.x[i] + t * (s.x[i + 1] - s.x[i]), s.y[i] + t * (s.y[i + 1] - s.y[i])));
      }
    }
  }
  return n;
}

}  // namespace

cv::Rect legend_box(const Figure& f) {
  const Layout l = layout_of(f);
  int w = 0, h = 0;
  for (const auto& s : f.series) {
    if (s.name.empty()) continue;
    int base = 0;
    const cv::Size sz = cv::getTextSize(s.name, kFont, kLegendFont, 1, &base);
    w = std::max(w, sz.width + 40);
    h += sz.height + 10;
  }
  if (w == 0) return {};
  const cv::Rect& a = l.area;
  const int x0 = a.x + 6, x1 = a.x + a.width - 6 - w, y0 = a.y + 8, y1 = a.y + a.height - 6 - h;
  // The corner hiding the least data; ties go to top-left, top-right, bottom-left, bottom-right.
  cv::Rect best;
  int fewest = std::numeric_limits<int>::max();
  for (const cv::Point c : {cv::Point(x0, y0), cv::Point(x1, y0), cv::Point(x0, y1), cv::Point(x1, y1)}) {
    const cv::Rect box(c.x, c.y, w, h);
    // Data within a marker's size of the box counts: lines and markers are drawn that wide.
    const int n = data_inside(f, l, cv::Rect(box.x - 8, box.y - 8, box.width + 16, box.height + 16));
    if (n < fewest) fewest = n, best = box;
  }
  return best;
}

cv::Mat render(const Figure& f) {
  cv::Mat img(f.height, f.width, CV_8UC3, kWhite);
  const Layout l = layout_of(f);
  const cv::Rect area = l.area;
  const auto xr = l.xr, yr = l.yr;
  // Everything a series draws is clipped to the plot area.
  auto seg = [&](cv::Point a, cv::Point b, cv::Scalar c, int w) {
    if (cv::clipLine(area, a, b)) cv::line(img, a, b, c, w, cv::LINE_AA);
  };
  auto inside = [&](cv::Point p) { return area.contains(p); };

  const auto xt = ticks(xr[0], xr[1]), yt = ticks(yr[0], yr[1]);
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : 1, ystep = yt.size() > 1 ? yt[1] - yt[0] : 1;
  for (double v : xt) {
    const int x = cvRound(l.px(v));
    cv::line(img, {x, area.y}, {x, area.y + area.height}, kGrid, 1);
    cv::line(img, {x, area.y + area.height}, {x, area.y + area.height + 5}, kInk, 1);
    text(img, fmt(v, xstep), {x, area.y + area.height + 8}, 0.42, 1, 2);
  }
  for (double v : yt) {
    const int y = cvRound(l.py(v));
    cv::line(img, {area.x, y}, {area.x + area.width, y}, kGrid, 1);
    cv::line(img, {area.x - 5, y}, {area.x, y}, kInk, 1);
    text(img, fmt(v, ystep), {area.x - 8, y}, 0.42, 2, 1);
  }
  cv::rectangle(img, area, kInk, 1);
  if (f.diagonal) {
    const double lo = std::max(xr[0], yr[0]), hi = std::min(xr[1], yr[1]);
    for (double t = lo; t < hi; t += (hi - lo) / 40)
      seg(l.pt(t, t), l.pt(std::min(hi, t + (hi - lo) / 80), std::min(hi, t + (hi - lo) / 80)),
          cv::Scalar(150, 150, 150), 1);
  }
  for (std::size_t si = 0; si < f.series.size(); ++si) {
    const Series& s = f.series[si];
    const cv::Scalar c = bgr(s.rgb ? *s.rgb : palette(static_cast<int>(si)));
    const std::size_t n = std::min(s.x.size(), s.y.size());
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      if (i < s.yerr.size() && std::isfinite(s.yerr[i]) && s.yerr[i] > 0) {
        seg(l.pt(s.x[i], s.y[i] - s.yerr[i]), l.pt(s.x[i], s.y[i] + s.yerr[i]), c, 1);
        for (double e : {-s.yerr[i], s.yerr[i]})
          seg(l.pt(s.x[i], s.y[i] + e) - cv::Point(4, 0), l.pt(s.x[i], s.y[i] + e) + cv::Point(4, 0), c, 1);
      }
      if (s.style != Series::Style::kPoints && i + 1 < n && std::isfinite(s.x[i + 1]) && std::isfinite(s.y[i + 1]))
        seg(l.pt(s.x[i], s.y[i]), l.pt(s.x[i + 1], s.y[i + 1]), c, 2);
      if (s.style != Series::Style::kLine && inside(l.pt(s.x[i], s.y[i])))
        marker(img, l.pt(s.x[i], s.y[i]), s.marker, c);
    }
  }
  cv::rectangle(img, area, kInk, 1);
  if (!f.title.empty()) text(img, f.title, {f.width / 2, 12}, 0.6, 1, 2);
  text(img, f.xlabel, {area.x + area.width / 2, f.height - 12}, 0.5, 1, 0);
  vertical_text(img, f.ylabel, {18, area.y + area.height / 2}, 0.5);
  // Legend: in the corner of the plot area that hides the least data (legend_box).
  const cv::Rect box = legend_box(f);
  int ly = box.y + 2;
  for (std::size_t si = 0; si < f.series.size(); ++si) {
    const Series& s = f.series[si];
    if (s.name.empty()) continue;
    const cv::Scalar c = bgr(s.rgb ? *s.rgb : palette(static_cast<int>(si)));
    int base = 0;
    const cv::Size sz = cv::getTextSize(s.name, kFont, kLegendFont, 1, &base);
    const int lx = box.x;
    cv::rectangle(img, cv::Rect(lx, ly - 2, box.width, sz.height + 10), kWhite, cv::FILLED);
    if (s.style != Series::Style::kPoints)
      cv::line(img, {lx + 4, ly + sz.height / 2 + 2}, {lx + 24, ly + sz.height / 2 + 2}, c, 2, cv::LINE_AA);
    if (s.style != Series::Style::kLine) marker(img, {lx + 14, ly + sz.height / 2 + 2}, s.marker, c);
    text(img, s.name, {lx + 30, ly + sz.height + 1}, kLegendFont);
    ly += sz.height + 10;
  }
  return img;
}

cv::Mat render(const HeatMap& m) {
  cv::Mat img(m.height, m.width, CV_8UC3, kWhite);
  const int left = 80, right = 110, top = m.title.empty() ? 20 : 45, bottom = 60;
  const cv::Rect area(left, top, m.width - left - right, m.height - top - bottom);
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& row : m.z)
    for (double v : row)
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  if (!std::isfinite(lo)) lo = 0, hi = 1;
  if (hi - lo < 1e-12) hi = lo + 1;
  const std::size_t rows = m.z.size(), cols = rows ? m.z[0].size() : 0;
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t c = 0; c < cols && c < m.z[r].size(); ++c) {
      const int x0 = area.x + static_cast<int>(c * area.width / cols);
      const int x1 = area.x + static_cast<int>((c + 1) * area.width / cols);
      const int y1 = area.y + area.height - static_cast<int>(r * area.height / rows);
      const int y0 = area.y + area.height - static_cast<int>((r + 1) * area.height / rows);
      const double v = m.z[r][c];
      const cv::Scalar col = std::isfinite(v) ? bgr(diverging((v - lo) / (hi - lo))) : cv::Scalar(200, 200, 200);
      cv::rectangle(img, cv::Rect(x0, y0, std::max(1, x1 - x0), std::max(1, y1 - y0)), col, cv::FILLED);
    }
  cv::rectangle(img, area, kInk, 1);
  auto axis_ticks = [&](const std::vector<double>& centres, bool x_axis) {
    if (centres.empty()) return;
    const double step = centres.size() > 1 ? centres[1] - centres[0] : 1;
    const double a = centres.front() - step / 2, b = centres.back() + step / 2;
    const auto t = ticks(a, b, 6);
    const double tstep = t.size() > 1 ? t[1] - t[0] : 1;
    for (double v : t) {
      const double u = (v - a) / (b - a);
      if (x_axis) {
        const int x = area.x + cvRound(u * area.width);
        cv::line(img, {x, area.y + area.height}, {x, area.y + area.height + 5}, kInk, 1);
        text(img, fmt(v, tstep), {x, area.y + area.height + 8}, 0.42, 1, 2);
      } else {
        const int y = area.y + area.height - cvRound(u * area.height);
        cv::line(img, {area.x - 5, y}, {area.x, y}, kInk, 1);
        text(img, fmt(v, tstep), {area.x - 8, y}, 0.42, 2, 1);
      }
    }
  };
  axis_ticks(m.x, true);
  axis_ticks(m.y, false);
  // Colour bar.
  const cv::Rect bar(area.x + area.width + 20, area.y, 20, area.height);
  for (int i = 0; i < bar.height; ++i) {
    const double t = 1.0 - static_cast<double>(i) / std::max(1, bar.height - 1);
    cv::line(img, {bar.x, bar.y + i}, {bar.x + bar.width - 1, bar.y + i}, bgr(diverging(t)), 1);
  }
  cv::rectangle(img, bar, kInk, 1);
  const auto bt = ticks(lo, hi, 6);
  const double bstep = bt.size() > 1 ? bt[1] - bt[0] : 1;
  for (double v : bt) {
    const int y = bar.y + bar.height - cvRound((v - lo) / (hi - lo) * bar.height);
    cv::line(img, {bar.x + bar.width, y}, {bar.x + bar.width + 4, y}, kInk, 1);
    text(img, fmt(v, bstep), {bar.x + bar.width + 7, y}, 0.4, 0, 1);
  }
  if (!m.colorbar_label.empty()) vertical_text(img, m.colorbar_label, {m.width - 12, bar.y + bar.height / 2}, 0.45);
  if (!m.title.empty()) text(img, m.title, {m.width / 2, 12}, 0.6, 1, 2);
  text(img, m.xlabel, {area.x + area.width / 2, m.height - 12}, 0.5, 1, 0);
  vertical_text(img, m.ylabel, {18, area.y + area.height / 2}, 0.5);
  return img;
}

std::string encode_png(const cv::Mat& image) {
  std::vector<unsigned char> buf;
  if (!cv::imencode(".png", image, buf)) throw std::runtime_error("PNG encoding failed");
  return std::string(buf.begin(), buf.end());
}

void write_png(const cv::Mat& image, const std::filesystem::path& path) {
  write_file_atomic(path, encode_png(image));
}

}  // namespace reorient::plot
