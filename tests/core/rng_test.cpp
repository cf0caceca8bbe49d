#include "engine/core/rng.h"

#include <gtest/gtest.h>

#include <cmath>

namespace reorient {
namespace {

TEST(Rng, SameSeedSameStream) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    EXPECT_NE(x, c.next_u64());
  }
}

TEST(Rng, UniformAndNormalMoments) {
  Rng r(1);
  double s = 0, s2 = 0, n = 0, n2 = 0;
  const int k = 200000;
  for (int i = 0; i < k; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    s += u;
    s2 += u * u;
    const double g = r.normal();
    n += g;
    n2 += g * g;
  }
  EXPECT_NEAR(s / k, 0.5, 0.005);
  EXPECT_NEAR(s2 / k - 0.25, 1.0 / 12.0, 0.002);
  EXPECT_NEAR(n / k, 0.0, 0.01);
  EXPECT_NEAR(n2 / k, 1.0, 0.02);
}

TEST(Rng, BelowIsInRangeAndCoversIt) {
  Rng r(3);
  int counts[7] = {};
  for (int i = 0; i < 70000; ++i) {
    const auto v = r.below(7);
    ASSERT_LT(v, 7u);
    ++counts[v];
  }
  for (int c : counts) EXPECT_NEAR(c, 10000, 500);
  EXPECT_THROW(r.below(0), std::invalid_argument);
}

TEST(Rng, StateRoundTripResumesTheExactStream) {
  Rng r(9);
  r.normal();  // leaves a cached spare normal
  const std::string st = r.state();
  std::vector<double> expect;
  for (int i = 0; i < 10; ++i) expect.push_back(r.normal());
  Rng q(0);
  q.set_state(st);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(q.normal(), expect[i]);
  EXPECT_THROW(q.set_state("zz"), std::invalid_argument);
  EXPECT_THROW(q.set_state(std::string(65, 'g')), std::invalid_argument);
}

TEST(Rng, SplitStreamsDiffer) {
  Rng r(5);
  Rng a = r.split(0), b = r.split(1), a2 = r.split(0);
  EXPECT_NE(a.next_u64(), b.next_u64());
  a = r.split(0);
  EXPECT_EQ(a.next_u64(), a2.next_u64());
}

}  // namespace
}  // namespace reorient
