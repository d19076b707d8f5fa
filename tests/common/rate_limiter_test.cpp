// SPDX-License-Identifier: MIT
#include "lucid/common/rate_limiter.hpp"

#include <gtest/gtest.h>

#include <thread>

#include "lucid/common/spsc_queue.hpp"

namespace lucid {
namespace {

TEST(RateLimiter, AllowsTheBurstThenTheSustainedRate) {
  RateLimiter r(20.0, 10.0);
  int allowed = 0;
  for (int i = 0; i < 1000; ++i) allowed += r.allow(0) ? 1 : 0;  // a flood at one instant
  EXPECT_EQ(allowed, 10);
  EXPECT_EQ(r.refused(), 990);
  // One second later: 20 more tokens, capped at the burst of 10.
  allowed = 0;
  for (int i = 0; i < 1000; ++i) allowed += r.allow(1000000) ? 1 : 0;
  EXPECT_EQ(allowed, 10);
  // 60 ms later: 1.2 tokens, so one event.
  EXPECT_TRUE(r.allow(1060000));
  EXPECT_FALSE(r.allow(1060000));
}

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
