// SPDX-License-Identifier: MIT
#include "lucid/core/rate_limiter.hpp"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace lucid
