// SPDX-License-Identifier: MIT
#include "lucid/common/histogram.hpp"

#include <gtest/gtest.h>

namespace lucid {
namespace {

TEST(MicrosHistogram, QuantilesOfUniformValues) {
  MicrosHistogram h(1000);
  for (int v = 1; v <= 100; ++v) h.record(v);
  EXPECT_EQ(h.count(), 100);
  EXPECT_DOUBLE_EQ(h.quantile(0.5), 50.0);
  EXPECT_DOUBLE_EQ(h.quantile(0.99), 99.0);
  EXPECT_DOUBLE_EQ(h.quantile(1.0), 100.0);
  EXPECT_EQ(h.max(), 100);
  EXPECT_EQ(h.count_above(90), 10);
}

TEST(MicrosHistogram, OverflowKeepsTheMaximum) {
  MicrosHistogram h(10);
  h.record(5);
  h.record(5000);
  EXPECT_EQ(h.max(), 5000);
  EXPECT_DOUBLE_EQ(h.quantile(1.0), 5000.0);
  EXPECT_EQ(h.count_above(10), 1);
}

TEST(MicrosHistogram, EmptyIsZero) {
  MicrosHistogram h(10);
  EXPECT_DOUBLE_EQ(h.quantile(0.5), 0.0);
  EXPECT_EQ(h.max(), 0);
}

}  // namespace
}  // namespace lucid
