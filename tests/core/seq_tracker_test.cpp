// SPDX-License-Identifier: MIT
#include "lucid/core/seq_tracker.hpp"

#include <gtest/gtest.h>

namespace lucid {
namespace {

TEST(SeqTracker, CountsGapsDuplicatesAndReordering) {
  SeqTracker t;
  EXPECT_EQ(t.observe(5), SeqTracker::Result::kFirst);
  EXPECT_EQ(t.observe(6), SeqTracker::Result::kNext);
  EXPECT_EQ(t.observe(6), SeqTracker::Result::kDuplicate);
  EXPECT_EQ(t.observe(10), SeqTracker::Result::kGap);
  EXPECT_EQ(t.observe(8), SeqTracker::Result::kOutOfOrder);
  EXPECT_EQ(t.observe(11), SeqTracker::Result::kNext);
  EXPECT_EQ(t.received(), 4);
  EXPECT_EQ(t.lost(), 3);  // 7, 8, 9 (8 came late and is not counted as received)
  EXPECT_EQ(t.gap_events(), 1);
  EXPECT_EQ(t.duplicates(), 1);
  EXPECT_EQ(t.out_of_order(), 1);
  EXPECT_EQ(t.last(), 11);
}

}  // namespace
}  // namespace lucid
