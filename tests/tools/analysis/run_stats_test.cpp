// SPDX-License-Identifier: MIT
// The analysis library against hand-computed values.
#include "lucid/analysis/run_stats.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace lucid::analysis {
namespace {

TEST(RunStats, RmsMeanAndMaxOfAKnownSignal) {
  RunStats s;
  for (const double x : {3.0, -4.0, 0.0, 1.0}) s.add(x);
  EXPECT_EQ(s.count(), 4);
  EXPECT_DOUBLE_EQ(s.rms(), std::sqrt((9.0 + 16.0 + 0.0 + 1.0) / 4.0));
  EXPECT_DOUBLE_EQ(s.mean(), 0.0);
  EXPECT_DOUBLE_EQ(s.mean_abs(), 2.0);
  EXPECT_EQ(s.max_abs(), 4.0);
}

TEST(RunStats, EmptyIsNanAndANonFiniteValueMakesTheRmsNanAndTheMaxInfinite) {
  RunStats empty;
  EXPECT_TRUE(std::isnan(empty.rms()));
  EXPECT_EQ(empty.max_abs(), 0.0);
  RunStats s;
  s.add(2.0);
  s.add(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(s.count(), 2);
  EXPECT_EQ(s.nonfinite(), 1);
  EXPECT_TRUE(std::isnan(s.rms()));  // never a finite, smaller RMS: the run must not look better
  EXPECT_TRUE(std::isnan(s.mean()));
  EXPECT_TRUE(std::isinf(s.max_abs()));
}

TEST(TransparencyRatio, IsTheQuotientAndNanForANonPositivePassiveRms) {
  EXPECT_DOUBLE_EQ(transparency_ratio(0.06, 18.0), 0.06 / 18.0);
  EXPECT_TRUE(std::isnan(transparency_ratio(1.0, 0.0)));
  EXPECT_TRUE(std::isnan(transparency_ratio(1.0, std::numeric_limits<double>::infinity())));
  EXPECT_TRUE(std::isnan(transparency_ratio(1.0, std::nan(""))));
}

TEST(Percentile, IsTheNearestRank) {
  const std::vector<double> v = {15, 20, 35, 40, 50};  // the textbook example
  EXPECT_EQ(percentile(v, 5), 15);
  EXPECT_EQ(percentile(v, 30), 20);
  EXPECT_EQ(percentile(v, 40), 20);
  EXPECT_EQ(percentile(v, 50), 35);
  EXPECT_EQ(percentile(v, 100), 50);
  EXPECT_EQ(percentile(v, 0), 15);
  EXPECT_TRUE(std::isnan(percentile({}, 50)));
}

TEST(Window, StartsAtTheStartWithRoundingSlack) {
  EXPECT_TRUE(in_window(0.5, 0.5));
  EXPECT_TRUE(in_window(0.5 - 1e-12, 0.5));
  EXPECT_FALSE(in_window(0.4999, 0.5));
}

}  // namespace
}  // namespace lucid::analysis
