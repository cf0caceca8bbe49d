#include "engine/learn/schedule.h"

#include <gtest/gtest.h>

#include <cmath>

namespace reorient::learn {
namespace {

TEST(Schedule, WarmupIsLinearThenCosineToMin) {
  const double base = 1e-3, lo = 1e-5;
  EXPECT_DOUBLE_EQ(warmup_cosine_lr(0, 110, 10, base, lo), base * 0.1);
  EXPECT_DOUBLE_EQ(warmup_cosine_lr(4, 110, 10, base, lo), base * 0.5);
  EXPECT_DOUBLE_EQ(warmup_cosine_lr(10, 110, 10, base, lo), base);
  EXPECT_NEAR(warmup_cosine_lr(60, 110, 10, base, lo), lo + 0.5 * (base - lo), 1e-15);
  EXPECT_NEAR(warmup_cosine_lr(110, 110, 10, base, lo), lo, 1e-15);
  EXPECT_NEAR(warmup_cosine_lr(500, 110, 10, base, lo), lo, 1e-15);
  for (int s = 10; s < 110; ++s)
    EXPECT_GE(warmup_cosine_lr(s, 110, 10, base, lo), warmup_cosine_lr(s + 1, 110, 10, base, lo));
}

TEST(Schedule, NoWarmupStartsAtBase) {
  EXPECT_DOUBLE_EQ(warmup_cosine_lr(0, 100, 0, 2.0, 0.0), 2.0);
}

}  // namespace
}  // namespace reorient::learn
