#include "engine/core/stats.h"

#include <gtest/gtest.h>

#include <cmath>

namespace reorient::stats {
namespace {

TEST(Stats, PearsonOfLinearAndAntiLinear) {
  std::vector<double> x = {1, 2, 3, 4, 5}, y = {2, 4, 6, 8, 10}, z = {5, 4, 3, 2, 1};
  EXPECT_NEAR(pearson(x, y), 1.0, 1e-12);
  EXPECT_NEAR(pearson(x, z), -1.0, 1e-12);
  EXPECT_TRUE(std::isnan(pearson(x, {1, 1, 1, 1, 1})));
}

TEST(Stats, PearsonHandComputed) {
  // x = 1..4, y = 1,3,2,4: cov = 1.0 (sum dx*dy = 4 * ... ) -> r = 0.8
  EXPECT_NEAR(pearson({1, 2, 3, 4}, {1, 3, 2, 4}), 0.8, 1e-12);
}

TEST(Stats, RanksAverageTies) {
  const auto r = ranks({10, 20, 20, 5});
  EXPECT_EQ(r, (std::vector<double>{2, 3.5, 3.5, 1}));
}

TEST(Stats, SpearmanIsOneForMonotone) {
  EXPECT_NEAR(spearman({1, 2, 3, 4, 5}, {1, 8, 27, 64, 125}), 1.0, 1e-12);
}

TEST(Stats, LinearFitAndR2) {
  const auto f = linear_fit({0, 1, 2, 3}, {1, 3, 5, 7});
  EXPECT_NEAR(f.slope, 2, 1e-12);
  EXPECT_NEAR(f.intercept, 1, 1e-12);
  EXPECT_NEAR(f.r2, 1, 1e-12);
  // y = 0,2,1,3 on x=0..3: slope 0.8, intercept 0.3; residuals -.3,.9,-.9,.3: ss_res 1.8, ss_tot 5
  const auto g = linear_fit({0, 1, 2, 3}, {0, 2, 1, 3});
  EXPECT_NEAR(g.slope, 0.8, 1e-12);
  EXPECT_NEAR(g.r2, 1 - 1.8 / 5.0, 1e-12);
}

TEST(Stats, BinBy) {
  const auto b = bin_by({0.0, 0.1, 0.6, 1.0, 2.0}, {1, 3, 5, 7, 9}, 0, 1, 2);
  ASSERT_EQ(b.count, (std::vector<std::size_t>{2, 2}));
  EXPECT_DOUBLE_EQ(b.mean[0], 2);
  EXPECT_DOUBLE_EQ(b.mean[1], 6);
  EXPECT_NEAR(b.stddev[0], std::sqrt(2.0), 1e-12);
  EXPECT_DOUBLE_EQ(b.centre[1], 0.75);
  EXPECT_THROW(bin_by({}, {}, 1, 0, 2), std::invalid_argument);
}

TEST(Stats, MeanAbsoluteError) {
  EXPECT_DOUBLE_EQ(mean_absolute_error({1, 2, 3}, {2, 2, 5}), 1.0);
}

}  // namespace
}  // namespace reorient::stats
