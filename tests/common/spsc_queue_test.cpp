// SPDX-License-Identifier: MIT
#include "lucid/common/spsc_queue.hpp"

#include <gtest/gtest.h>

#include <thread>

namespace lucid {
namespace {

TEST(SpscQueue, KeepsOrderRefusesWhenFullAndCrossesThreads) {
  SpscQueue<int, 4> q;
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(q.push(i));
  EXPECT_FALSE(q.push(99));
  int v = -1;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(q.pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(q.pop(v));

  SpscQueue<long, 64> big;
  constexpr long kN = 200000;
  std::thread producer([&] {
    for (long i = 0; i < kN;) {
      if (big.push(i)) ++i;
    }
  });
  long expected = 0;
  while (expected < kN) {
    long got = 0;
    if (big.pop(got)) {
      ASSERT_EQ(got, expected);
      ++expected;
    }
  }
  producer.join();
}

}  // namespace
}  // namespace lucid
