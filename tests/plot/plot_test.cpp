#include "engine/plot/plot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>

namespace reorient::plot {
namespace {

int count_colour(const cv::Mat& img, const std::array<int, 3>& rgb, int tol = 30) {
  int n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const auto& p = img.at<cv::Vec3b>(y, x);
      if (std::abs(p[2] - rgb[0]) < tol && std::abs(p[1] - rgb[1]) < tol && std::abs(p[0] - rgb[2]) < tol) ++n;
    }
  return n;
}

TEST(Plot, TicksAreNiceAndCoverTheRange) {
  const auto t = ticks(0, 3.14159, 6);
  ASSERT_GE(t.size(), 4u);
  EXPECT_DOUBLE_EQ(t.front(), 0.0);
  EXPECT_LE(t.back(), 3.14159);
  EXPECT_NEAR(t[1] - t[0], 0.5, 1e-12);
  const auto u = ticks(-1e-3, 1e-3, 4);
  EXPECT_NEAR(u[1] - u[0], 5e-4, 1e-15);
}

TEST(Plot, DivergingRampEnds) {
  EXPECT_GT(diverging(0)[2], diverging(0)[0]);  // blue
  EXPECT_GT(diverging(1)[0], diverging(1)[2]);  // red
  EXPECT_GT(diverging(0.5)[1], 240);            // white
}

TEST(Plot, LineFigureDrawsSeriesInItsColour) {
  Figure f;
  f.title = "t";
  f.xlabel = "x";
  f.ylabel = "y";
  Series s;
  s.name = "a";
  for (int i = 0; i < 20; ++i) s.x.push_back(i), s.y.push_back(std::sin(i * 0.3)), s.yerr.push_back(0.1);
  s.rgb = std::array<int, 3>{200, 0, 0};
  f.series.push_back(s);
  const cv::Mat img = render(f);
  EXPECT_EQ(img.cols, f.width);
  EXPECT_GT(count_colour(img, {200, 0, 0}), 300);
  // PNG round trip
  const std::string png = encode_png(img);
  const cv::Mat back = cv::imdecode(std::vector<uchar>(png.begin(), png.end()), cv::IMREAD_COLOR);
  EXPECT_EQ(back.rows, img.rows);
}

TEST(Plot, OutOfRangeDataIsClipped) {
  Figure f;
  f.xlim = std::array<double, 2>{0, 1};
  f.ylim = std::array<double, 2>{0, 1};
  Series s;
  s.x = {-10, 10};
  s.y = {-10, 10};
  s.rgb = std::array<int, 3>{0, 200, 0};
  f.series.push_back(s);
  const cv::Mat img = render(f);
  // Nothing green in the left margin.
  EXPECT_EQ(count_colour(img(cv::Rect(0, 0, 60, img.rows)), {0, 200, 0}), 0);
  EXPECT_GT(count_colour(img, {0, 200, 0}), 100);
}

// Curves that run along the top of the plot (the same-axis cosines, all near 1) must not be
// hidden behind the legend: it moves to a corner where there is no data.
TEST(Plot, LegendGoesWhereItHidesNoData) {
  Figure f;
  f.ylim = std::array<double, 2>{-1, 1};
  const std::array<int, 3> colours[] = {{200, 0, 0}, {0, 160, 0}, {0, 0, 200}};
  for (int k = 0; k < 3; ++k) {
    Series s;
    s.name = "axis " + std::to_string(k) + ": angle vs previous";
    for (int i = 0; i < 18; ++i) s.x.push_back(20 + 10 * i), s.y.push_back(0.995);
    s.rgb = colours[k];
    f.series.push_back(s);
  }
  const cv::Rect box = legend_box(f);
  EXPECT_GT(box.y, f.height / 2) << "legend over the curves at the top";
  // The curve's left end (the first points, where a top-left legend would sit) is visible.
  const cv::Mat img = render(f);
  const cv::Mat top_left = img(cv::Rect(80, 10, (f.width - 100) / 4, 40));
  EXPECT_GT(count_colour(top_left, colours[2]), 40);

  // Data everywhere but the bottom-right: the legend goes there.
  Figure g;
  Series d;
  d.name = "d";
  d.style = Series::Style::kPoints;
  for (int i = 0; i <= 20; ++i)
    for (int j = 0; j <= 20; ++j)
      if (i < 14 || j > 6) d.x.push_back(i), d.y.push_back(j);
  g.series.push_back(d);
  const cv::Rect corner = legend_box(g);
  EXPECT_GT(corner.x, g.width / 2);
  EXPECT_GT(corner.y, g.height / 2);
  // No named series: no legend.
  g.series[0].name.clear();
  EXPECT_TRUE(legend_box(g).empty());
}

TEST(Plot, HeatMapUsesBlueForLowAndRedForHigh) {
  HeatMap m;
  m.x = {0, 1};
  m.y = {0, 1};
  m.z = {{0, 0}, {1, 1}};  // bottom row low, top row high
  const cv::Mat img = render(m);
  const cv::Vec3b low = img.at<cv::Vec3b>(img.rows - 70, 150), high = img.at<cv::Vec3b>(60, 150);
  EXPECT_GT(low[0], low[2]);    // BGR: blue > red
  EXPECT_GT(high[2], high[0]);  // red > blue
}

}  // namespace
}  // namespace reorient::plot
