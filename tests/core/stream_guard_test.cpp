// SPDX-License-Identifier: MIT
// StreamGuard against hand-computed verdicts: the seq/identity rules of docs/SAFETY.md.
#include "lucid/core/stream_guard.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>

namespace lucid {
namespace {

using V = StreamGuard::Verdict;
constexpr int64_t kA = 0x1234;
constexpr int64_t kB = 0x5678;
constexpr int64_t kTickUs = 200;  // 5 kHz

StreamGuard guard() { return StreamGuard(StreamGuardConfig{5000.0, 50, 500000}); }

TEST(StreamGuard, FollowsOneStreamAndCountsGapsDuplicatesAndReordering) {
  StreamGuard g = guard();
  EXPECT_EQ(g.observe(kA, 0, 0), V::kFirst);
  EXPECT_EQ(g.observe(kA, 1, kTickUs), V::kNext);
  EXPECT_EQ(g.observe(kA, 1, kTickUs), V::kDuplicate);
  EXPECT_EQ(g.observe(kA, 4, 4 * kTickUs), V::kGap);
  EXPECT_EQ(g.tracker().lost(), 2);
  EXPECT_EQ(g.observe(kA, 3, 4 * kTickUs), V::kOutOfOrder);
  EXPECT_EQ(g.stream_id(), kA);
}

TEST(StreamGuard, AFutureSeqOnALiveStreamIsRefusedAndTheRealSamplesGoOn) {
  // The hostile test: one SENSOR with seq = live + 10^6 made every real sample "out of order".
  StreamGuard g = guard();
  for (int64_t k = 0; k <= 1000; ++k) ASSERT_TRUE(StreamGuard::is_new(g.observe(kA, k, k * kTickUs)));
  EXPECT_EQ(g.observe(kA, 1000 + 1000000, 1000 * kTickUs + 10), V::kFutureSeq);
  EXPECT_EQ(g.observe(kA, std::numeric_limits<int64_t>::max(), 1000 * kTickUs + 20), V::kFutureSeq);
  EXPECT_EQ(g.observe(kA, 1001, 1001 * kTickUs), V::kNext);
  EXPECT_EQ(g.future_seqs(), 2);
  EXPECT_EQ(g.tracker().last(), 1001);
}

TEST(StreamGuard, AForwardJumpTheElapsedTimeExplainsIsAGap) {
  StreamGuard g = guard();
  ASSERT_EQ(g.observe(kA, 0, 0), V::kFirst);
  // 0.1 s without samples (500 ticks) at the consumer: the producer's seq moved on by 500.
  EXPECT_EQ(g.observe(kA, 500, 100000), V::kGap);
  // Right after, 50 ticks of margin on top of 1.5x the elapsed ticks, no more.
  EXPECT_EQ(g.observe(kA, 550, 100000), V::kGap);
  EXPECT_EQ(g.observe(kA, 601, 100000), V::kFutureSeq);
}

TEST(StreamGuard, ASecondStreamIsAConflictWhileTheFirstLivesAndTakesOverWhenItIsDead) {
  StreamGuard g = guard();
  ASSERT_EQ(g.observe(kA, 0, 0), V::kFirst);
  ASSERT_EQ(g.observe(kA, 1, kTickUs), V::kNext);
  EXPECT_EQ(g.observe(kB, 0, 2 * kTickUs), V::kForeign);  // a second plant, or a replay onto a live set
  EXPECT_EQ(g.conflicts(), 1);
  EXPECT_TRUE(g.conflict_recent(2 * kTickUs + 1000, 500000));
  EXPECT_EQ(g.observe(kA, 2, 2 * kTickUs), V::kNext);  // never merged: the first goes on
  // The first falls silent for the takeover time: the second is a restart.
  EXPECT_EQ(g.observe(kB, 7, 2 * kTickUs + 499999), V::kForeign);
  EXPECT_EQ(g.observe(kB, 8, 2 * kTickUs + 500000), V::kTakeover);
  EXPECT_EQ(g.stream_id(), kB);
  EXPECT_FALSE(g.conflict_recent(2 * kTickUs + 500000, 500000));  // its own samples were the conflict
  EXPECT_EQ(g.observe(kA, 3, 2 * kTickUs + 500100), V::kForeign);
  EXPECT_TRUE(g.conflict_recent(2 * kTickUs + 500100, 500000));
}

TEST(StreamGuard, ASeqZeroMidRunOfTheSameStreamIsOutOfOrderNotARestart) {
  StreamGuard g = guard();
  for (int64_t k = 0; k < 100; ++k) ASSERT_TRUE(StreamGuard::is_new(g.observe(kA, k, k * kTickUs)));
  EXPECT_EQ(g.observe(kA, 0, 100 * kTickUs), V::kOutOfOrder);
  EXPECT_EQ(g.tracker().last(), 99);
}

TEST(StreamGuard, ASilentStreamResynchronisesAtAnySeqWithoutARestart) {
  StreamGuard g = guard();
  ASSERT_EQ(g.observe(kA, 0, 0), V::kFirst);
  EXPECT_EQ(g.observe(kA, 10000000, 600000), V::kResync);  // silent 0.6 s: wherever it is now
  EXPECT_EQ(g.observe(kA, 10000001, 600200), V::kNext);
  EXPECT_EQ(g.resyncs(), 1);
  EXPECT_EQ(g.takeovers(), 0);
}

TEST(StreamGuard, OneAbsurdSeqCannotWedgeTheStream) {
  // INT64_MAX accepted as the first sample: the real ones are "out of order" only until the
  // absurd one is as old as the takeover time, then the stream resynchronises on them.
  StreamGuard g = guard();
  ASSERT_EQ(g.observe(kA, std::numeric_limits<int64_t>::max(), 0), V::kFirst);
  EXPECT_EQ(g.observe(kA, 100, 1000), V::kOutOfOrder);
  EXPECT_EQ(g.observe(kA, 2600, 500000), V::kResync);
  EXPECT_EQ(g.observe(kA, 2601, 500200), V::kNext);
}

TEST(StreamGuard, ARealGapProcessedInABurstIsConfirmedByTheSeqsAfterIt) {
  // A backlog with a kernel drop: 500 seqs missing, read microseconds apart.
  StreamGuard g = guard();
  for (int64_t k = 0; k <= 100; ++k) ASSERT_TRUE(StreamGuard::is_new(g.observe(kA, k, k * kTickUs)));
  const int64_t t = 100 * kTickUs + 5;
  EXPECT_EQ(g.observe(kA, 600, t), V::kFutureSeq);
  EXPECT_EQ(g.observe(kA, 601, t + 1), V::kFutureSeq);
  EXPECT_EQ(g.observe(kA, 602, t + 2), V::kGap);  // the third in a row confirms it
  EXPECT_EQ(g.observe(kA, 603, t + 3), V::kNext);
  EXPECT_EQ(g.tracker().lost(), 501);
  // A lone forged jump is never confirmed by the real samples after it.
  EXPECT_EQ(g.observe(kA, 1000603, t + 4), V::kFutureSeq);
  EXPECT_EQ(g.observe(kA, 604, t + 200), V::kNext);
}

TEST(StreamGuard, IdZeroAndNegativeSeqsAreInvalid) {
  StreamGuard g = guard();
  EXPECT_EQ(g.observe(0, 0, 0), V::kInvalid);
  EXPECT_EQ(g.observe(kA, -1, 0), V::kInvalid);
  EXPECT_FALSE(g.locked());
  EXPECT_EQ(g.invalid(), 2);
}

TEST(SeqGapFor, AGapPassesItsLostSeqsAResyncIsBeyondAnyLimitTheRestIsNone) {
  EXPECT_EQ(seq_gap_for(V::kGap, 7, 10), 7);
  EXPECT_EQ(seq_gap_for(V::kResync, 0, 10), 11);
  EXPECT_EQ(seq_gap_for(V::kNext, 0, 10), 0);
  EXPECT_EQ(seq_gap_for(V::kTakeover, -3, 10), 0);  // a new stream: its tracker starts again
  EXPECT_EQ(seq_gap_for(V::kFirst, 0, 10), 0);
}

}  // namespace
}  // namespace lucid
