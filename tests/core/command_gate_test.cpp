// SPDX-License-Identifier: MIT
// CommandGate: what a drive applies, against hand-computed cases (docs/SAFETY.md, commands).
#include "lucid/core/command_gate.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

namespace lucid {
namespace {

using V = CommandGate::Verdict;
constexpr int64_t kStream = 77;
constexpr int64_t kCtl = 5;
constexpr int64_t kTimeout = 10;  // ticks
constexpr int64_t kHold = 100;    // ticks
constexpr double kLimit = 250.0;

TEST(CommandGate, AppliesTheNewestCommandOfItsOwnStreamAndZeroAfterTheTimeout) {
  CommandGate g(kStream, kTimeout, kHold, kLimit);
  EXPECT_TRUE(g.force_for(0).timeout);
  g.published(0);
  EXPECT_EQ(g.offer(kStream, kCtl, 0, 3.5), V::kAccepted);
  EXPECT_EQ(g.force_for(0).f_r_n, 3.5);
  EXPECT_FALSE(g.force_for(0).timeout);
  EXPECT_EQ(g.force_for(kTimeout - 1).f_r_n, 3.5);
  EXPECT_TRUE(g.force_for(kTimeout).timeout);
  EXPECT_EQ(g.force_for(kTimeout).f_r_n, 0.0);
}

TEST(CommandGate, AfterAWatchdogZeroOnlyAnAnswerToALaterSampleReenablesTheDrive) {
  // A controller late by more than the timeout: its backlog (computed before it knew the drive
  // was at zero) must not step the force back up.
  CommandGate g(kStream, kTimeout, kHold, kLimit);
  g.published(0);
  ASSERT_EQ(g.offer(kStream, kCtl, 0, 60.0), V::kAccepted);
  for (int64_t k = 1; k <= kTimeout + 2; ++k) g.published(k);
  EXPECT_FALSE(g.force_for(kTimeout - 1).timeout);
  EXPECT_TRUE(g.force_for(kTimeout).timeout);  // zero over the interval after sample 10
  EXPECT_TRUE(g.force_for(kTimeout + 1).timeout);
  EXPECT_EQ(g.offer(kStream, kCtl, 5, 60.0), V::kStale);         // the backlog
  EXPECT_EQ(g.offer(kStream, kCtl, kTimeout, 60.0), V::kStale);  // still before the zero
  EXPECT_TRUE(g.force_for(kTimeout + 2).timeout);
  EXPECT_EQ(g.offer(kStream, kCtl, kTimeout + 1, 0.2), V::kAccepted);  // sample 11 said DRIVE_TIMEOUT
  EXPECT_EQ(g.force_for(kTimeout + 2).f_r_n, 0.2);
}

TEST(CommandGate, AFutureSeqNeverLatchesTheDrive) {
  // The hostile test: one COMMAND with seq = live + 10^9 and 200 N held the drive for 15 034 ticks.
  CommandGate g(kStream, kTimeout, kHold, kLimit);
  for (int64_t k = 0; k < 100; ++k) {
    g.published(k);
    ASSERT_EQ(g.offer(kStream, kCtl, k, 1.0), V::kAccepted);
  }
  EXPECT_EQ(g.offer(kStream, kCtl, 99 + 1000000000, 200.0), V::kFutureSeq);
  EXPECT_EQ(g.offer(kStream, kCtl, std::numeric_limits<int64_t>::max(), 9.5), V::kFutureSeq);
  EXPECT_EQ(g.offer(kStream, kCtl, 100, 200.0), V::kFutureSeq);  // one ahead is a future too
  EXPECT_EQ(g.force_for(99).f_r_n, 1.0);
  EXPECT_TRUE(g.force_for(99 + kTimeout).timeout);  // the watchdog still fires
  EXPECT_EQ(g.count(V::kFutureSeq), 3);
  EXPECT_EQ(g.rejected(), 3);
}

TEST(CommandGate, RefusesForeignStaleOldNonFiniteAndInvalidCommands) {
  CommandGate g(kStream, kTimeout, kHold, kLimit);
  for (int64_t k = 0; k <= 50; ++k) g.published(k);
  EXPECT_EQ(g.offer(kStream + 1, kCtl, 50, 1.0), V::kForeignStream);
  EXPECT_EQ(g.offer(kStream, kCtl, 50 - kTimeout, 1.0), V::kStale);
  EXPECT_EQ(g.offer(kStream, kCtl, 50, std::nan("")), V::kNonFinite);
  EXPECT_EQ(g.offer(kStream, kCtl, 50, std::numeric_limits<double>::infinity()), V::kNonFinite);
  EXPECT_EQ(g.offer(0, kCtl, 50, 1.0), V::kInvalid);
  EXPECT_EQ(g.offer(kStream, 0, 50, 1.0), V::kInvalid);
  EXPECT_EQ(g.offer(kStream, kCtl, -1, 1.0), V::kInvalid);
  EXPECT_EQ(g.offer(kStream, kCtl, 49, 2.0), V::kAccepted);
  EXPECT_EQ(g.offer(kStream, kCtl, 45, 3.0), V::kStale);  // older than the one in force
  EXPECT_EQ(g.force_for(50).f_r_n, 2.0);
}

TEST(CommandGate, ClampsToTheDrivesOwnLimit) {
  CommandGate g(kStream, kTimeout, kHold, kLimit);
  g.published(0);
  ASSERT_EQ(g.offer(kStream, kCtl, 0, 1e300), V::kAccepted);
  EXPECT_EQ(g.force_for(0).f_r_n, kLimit);
  g.published(1);
  ASSERT_EQ(g.offer(kStream, kCtl, 1, -1e300), V::kAccepted);
  EXPECT_EQ(g.force_for(1).f_r_n, -kLimit);
}

TEST(CommandGate, TwoDifferentCommandsForOneSampleZeroTheDriveForTheHoldAndSaySo) {
  CommandGate g(kStream, kTimeout, kHold, kLimit);
  g.published(0);
  ASSERT_EQ(g.offer(kStream, kCtl, 0, 4.0), V::kAccepted);
  EXPECT_EQ(g.offer(kStream, kCtl, 0, 4.0), V::kDuplicate);  // a lockstep retry
  EXPECT_EQ(g.force_for(0).f_r_n, 4.0);
  EXPECT_FALSE(g.conflict_recent(0));
  EXPECT_EQ(g.offer(kStream, kCtl, 0, 40.0), V::kContentConflict);  // a forger racing the controller
  EXPECT_TRUE(g.force_for(0).timeout);
  EXPECT_EQ(g.force_for(0).f_r_n, 0.0);
  EXPECT_TRUE(g.conflict_recent(kHold - 1));
  // A forger pulsing after each timeout gets nothing: the hold is longer and every conflict extends it.
  for (int64_t k = 1; k <= kHold - 1; ++k) g.published(k);
  ASSERT_EQ(g.offer(kStream, kCtl, kHold - 1, 5.0), V::kAccepted);
  EXPECT_TRUE(g.force_for(kHold - 1).timeout);
  EXPECT_EQ(g.offer(kStream, kCtl, kHold - 1, 50.0), V::kContentConflict);
  for (int64_t k = kHold; k < 2 * kHold - 1; ++k) {
    g.published(k);
    EXPECT_TRUE(g.force_for(k).timeout) << k;
  }
  g.published(2 * kHold);
  ASSERT_EQ(g.offer(kStream, kCtl, 2 * kHold, 5.0), V::kAccepted);
  EXPECT_EQ(g.force_for(2 * kHold).f_r_n, 5.0);
  EXPECT_FALSE(g.conflict_recent(2 * kHold));
}

TEST(CommandGate, ASecondControllerIsAConflictWhileTheFirstLivesAndTakesOverWhenItIsSilent) {
  CommandGate g(kStream, kTimeout, kHold, kLimit);
  g.published(0);
  ASSERT_EQ(g.offer(kStream, kCtl, 0, 1.0), V::kAccepted);
  g.published(1);
  EXPECT_EQ(g.offer(kStream, kCtl + 1, 1, 9.0), V::kSourceConflict);
  EXPECT_TRUE(g.force_for(1).timeout);
  // Silent for the timeout only (a stalled controller): still a conflict, never a takeover.
  for (int64_t k = 2; k <= 1 + 2 * kTimeout; ++k) g.published(k);
  EXPECT_EQ(g.offer(kStream, kCtl + 1, 1 + 2 * kTimeout, 9.0), V::kSourceConflict);
  // Silent for the hold: another controller may take over.
  for (int64_t k = 2 + 2 * kTimeout; k <= 3 * kHold; ++k) g.published(k);
  EXPECT_EQ(g.offer(kStream, kCtl + 1, 3 * kHold, 9.0), V::kAccepted);
  EXPECT_EQ(g.source_id(), kCtl + 1);
  EXPECT_EQ(g.force_for(3 * kHold).f_r_n, 9.0);
}

}  // namespace
}  // namespace lucid
