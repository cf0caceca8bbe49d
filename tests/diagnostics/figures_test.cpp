#include "engine/diagnostics/figures.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cstdlib>

#include "engine/diagnostics/rotation_tsne.h"
#include "engine/plot/plot.h"

namespace reorient::diagnostics {
namespace {

// Pixels within `tol` of an RGB colour.
int count_colour(const cv::Mat& img, const std::array<int, 3>& rgb, int tol = 25) {
  int n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const auto& p = img.at<cv::Vec3b>(y, x);
      if (std::abs(p[2] - rgb[0]) < tol && std::abs(p[1] - rgb[1]) < tol &&
          std::abs(p[0] - rgb[2]) < tol)
        ++n;
    }
  return n;
}

TEST(Figures, SweepHeatMapsSpanBlueToRed) {
  AnalyticEmbedder e(1.0, 16);
  SweepSettings s;
  s.step_degrees = 30;
  s.resamplings = 1;
  const SweepResult r = rotation_sweep(e, library_object("peach"), s);
  const cv::Mat img = sweep_figure(r, "analytic");
  if (const char* dir = std::getenv("REORIENT_FIGURE_DIR"))
    plot::write_png(img, std::string(dir) + "/sweep.png");
  EXPECT_EQ(img.cols, 3 * 600);
  EXPECT_GT(count_colour(img, plot::diverging(0.0)), 200);  // the (0, 0) cell and the bar
  EXPECT_GT(count_colour(img, plot::diverging(1.0)), 200);
  EXPECT_FALSE(plot::encode_png(img).empty());
}

TEST(Figures, AxisCosineAndCalibrationDrawTheirSeries) {
  AnalyticEmbedder e(1.0, 16);
  AxisCosineSettings a;
  a.resamplings = 1;
  const cv::Mat ac = axis_cosine_figure(axis_delta_cosine(e, library_object("pear"), a), "analytic");
  EXPECT_EQ(ac.cols, 1600);
  for (int i = 0; i < 3; ++i) EXPECT_GT(count_colour(ac, plot::palette(i), 20), 100) << i;
  CalibrationSettings c;
  c.pairs = 60;
  std::vector<CalibrationResult> rs = {calibration(e, library_object("pear"), c)};
  c.seed += 1;  // the analytic embedder ignores the object: other pairs, or the points coincide
  rs.push_back(calibration(e, library_object("tuna_can"), c));
  const cv::Mat cal = calibration_figure(rs, "analytic");
  if (const char* dir = std::getenv("REORIENT_FIGURE_DIR")) {
    plot::write_png(cal, std::string(dir) + "/calibration.png");
    plot::write_png(ac, std::string(dir) + "/axis_cosine.png");
  }
  EXPECT_GT(count_colour(cal, plot::palette(0), 20), 100);
  EXPECT_GT(count_colour(cal, plot::palette(1), 20), 100);
}

TEST(Figures, TsneScatterHasAngleColoursAndAColourBar) {
  AnalyticEmbedder e(1.0, 16);
  RotationSamplesSettings s;
  s.step_degrees = 20;
  s.resamplings = 4;  // 3 axes × 10 angles × 4 = 120 points
  TsneOptions o;
  o.perplexity = 10;
  o.learning_rate.reset();  // auto: 50 for 120 points
  const RotationTsneResult r = rotation_tsne(e, library_object("pear"), s, o);
  ASSERT_EQ(r.tsne.embedding.rows(), 120);
  const cv::Mat img = colored_scatter(r.tsne.embedding, r.deg, r.axis, {"X axis", "Y axis", "Z axis"},
                                      0, 180, "t-SNE", "angle (deg)");
  EXPECT_EQ(img.cols, 760 + 110);
  EXPECT_GT(count_colour(img, plot::diverging(1.0), 10), 100);
  EXPECT_GT(count_colour(img, plot::diverging(0.0), 10), 100);
  const json j = r.to_json(e.describe(), s, o);
  EXPECT_EQ(j["points"].size(), 120u);
  EXPECT_EQ(j["points"][119]["axis"], "Z");
  EXPECT_EQ(j["points"][119]["deg"], 180.0);
  EXPECT_EQ(j["kl"].size(), 20u);
  // Away from the identity the three axes' rotation curves are far apart in the analytic
  // embedding (|R_X(180) - R_Y(180)| = 2 sqrt(2), adjacent 20° samples 0.49): t-SNE keeps them
  // apart, so the 5 nearest 2-D neighbours of a >= 60° sample share its axis.
  std::vector<int> rows, axis;
  for (std::size_t i = 0; i < r.deg.size(); ++i)
    if (r.deg[i] >= 60) rows.push_back(static_cast<int>(i)), axis.push_back(r.axis[i]);
  Eigen::MatrixXd far(rows.size(), 2);
  for (std::size_t i = 0; i < rows.size(); ++i) far.row(i) = r.tsne.embedding.row(rows[i]);
  EXPECT_GE(knn_label_agreement(far, axis, 5), 0.9);
  if (const char* dir = std::getenv("REORIENT_FIGURE_DIR"))
    plot::write_png(img, std::string(dir) + "/tsne.png");
  // Too few samples for the perplexity is a config error naming the field.
  o.perplexity = 50;
  EXPECT_THROW(rotation_tsne(e, library_object("pear"), s, o), ConfigError);
}

TEST(Figures, SymmetryRendersShowBothRotatedClouds) {
  SymmetryPair p;
  p.axis1 = 0;
  p.deg1 = 110;
  p.axis2 = 2;
  p.deg2 = 135;
  p.cosine = 0.9;
  const cv::Mat img = symmetry_figure(library_object("medium_clamp"), p, 1024, 3);
  if (const char* dir = std::getenv("REORIENT_FIGURE_DIR"))
    plot::write_png(img, std::string(dir) + "/symmetry.png");
  EXPECT_EQ(img.cols, 4 * 320);
  const cv::Mat overlay = img(cv::Rect(3 * 320, 34, 320, 320));
  EXPECT_GT(count_colour(overlay, {215, 40, 40}, 30), 200);   // red: rotation 1
  EXPECT_GT(count_colour(overlay, {30, 90, 200}, 30), 200);   // blue: rotation 2
  EXPECT_GT(count_colour(overlay, {170, 170, 170}, 12), 50);  // grey reference
  // The two rotated RGB panels differ.
  cv::Mat a = img(cv::Rect(320, 34, 320, 320)), b = img(cv::Rect(640, 34, 320, 320)), d;
  cv::absdiff(a, b, d);
  EXPECT_GT(cv::countNonZero(d.reshape(1)), 2000);
}

}  // namespace
}  // namespace reorient::diagnostics
