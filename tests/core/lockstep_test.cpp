// SPDX-License-Identifier: MIT
// The sample side of the lockstep protocol and the real-time tick schedule, against
// hand-computed timelines.
#include "lucid/core/lockstep.hpp"

#include <gtest/gtest.h>

namespace lucid {
namespace {

using A = LockstepWait::Action;

TEST(LockstepWait, AnsweredAsSoonAsTheCommandForTheSampleOrANewerOneArrived) {
  LockstepWait w(/*timeout_us=*/100000, /*retry_us=*/20000);
  w.start(5, 1000);
  EXPECT_EQ(w.poll(4, 1000), A::kWait);  // the previous sample's command does not answer this one
  EXPECT_EQ(w.wait_budget_us(1000), 20000);
  EXPECT_EQ(w.poll(5, 1500), A::kAnswered);
  EXPECT_EQ(w.poll(-1, 1600), A::kAnswered);  // stays answered
  w.start(6, 2000);
  EXPECT_EQ(w.poll(7, 2000), A::kAnswered);
  EXPECT_EQ(w.resends(), 0);
  EXPECT_EQ(w.timeouts(), 0);
}

TEST(LockstepWait, ResendsEveryRetryIntervalAndTimesOutOnce) {
  LockstepWait w(/*timeout_us=*/50000, /*retry_us=*/20000);
  w.start(0, 0);
  EXPECT_EQ(w.poll(-1, 19999), A::kWait);
  EXPECT_EQ(w.poll(-1, 20000), A::kResend);
  EXPECT_EQ(w.poll(-1, 20001), A::kWait);  // not again until the next interval
  EXPECT_EQ(w.wait_budget_us(20001), 19999);
  EXPECT_EQ(w.poll(-1, 40001), A::kResend);
  EXPECT_EQ(w.wait_budget_us(40001), 9999);  // the timeout comes before the next resend
  EXPECT_EQ(w.poll(-1, 50000), A::kTimedOut);
  EXPECT_EQ(w.poll(-1, 60000), A::kAnswered);  // done: the caller has moved on
  EXPECT_EQ(w.resends(), 2);
  EXPECT_EQ(w.timeouts(), 1);
}

TEST(LockstepWait, AZeroTimeoutGivesUpAtOnceUnlessAlreadyAnswered) {
  LockstepWait w(0, 1000);
  w.start(3, 100);
  EXPECT_EQ(w.poll(3, 100), A::kAnswered);
  w.start(4, 100);
  EXPECT_EQ(w.poll(3, 100), A::kTimedOut);
}

TEST(TickSchedule, DeadlinesFollowTheRateAndAStallReanchorsTheSchedule) {
  TickSchedule s(/*rate_hz=*/5000.0, /*start_us=*/1000000, /*stall_us=*/1000);
  EXPECT_EQ(s.deadline_us(0), 1000000);
  EXPECT_EQ(s.deadline_us(3), 1000600);
  s.started(3, 1000650);  // 50 us late: neither an overrun nor a stall
  EXPECT_EQ(s.overruns(), 0);
  s.started(4, 1000800 + 300);  // 300 us late: more than a period
  EXPECT_EQ(s.overruns(), 1);
  EXPECT_EQ(s.stalls(), 0);
  EXPECT_EQ(s.deadline_us(5), 1001000);
  s.started(5, 1001000 + 5000);  // 5 ms late: a stall, simulated time pauses
  EXPECT_EQ(s.stalls(), 1);
  EXPECT_EQ(s.stalled_us(), 5000);
  EXPECT_EQ(s.overruns(), 2);
  EXPECT_EQ(s.deadline_us(6), 1006000 + 200);  // from the late start, not bursting to catch up
}

}  // namespace
}  // namespace lucid
