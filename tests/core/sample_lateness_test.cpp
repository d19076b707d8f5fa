// SPDX-License-Identifier: MIT
// SampleLateness against streams whose lateness is known by construction: the producer's
// timeline and the consumer's clock are generated separately (offset, drift, delays), and each
// sample's true extra delay is compared with what the class measures.
#include "lucid/core/sample_lateness.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

namespace lucid {
namespace {

constexpr int64_t kPeriodUs = 200;       // 5 kHz
constexpr int64_t kStartUs = 5'000'000;  // the consumer's monotonic clock at the first sample
constexpr int64_t kDelayUs = 80;         // the smallest transport delay
constexpr int64_t kHourUs = 3'600'000'000;
constexpr int64_t kWindowUs = SampleLateness::kBlocks * SampleLateness::kDefaultBlockUs;

/// The producer's timeline for tick k: `offset_us` from the consumer's clock, running at
/// (1 + drift_ppm 1e-6) of the nominal rate.
int64_t taken_us(int64_t k, int64_t offset_us, double drift_ppm) {
  return offset_us + static_cast<int64_t>(static_cast<double>(k * kPeriodUs) * (1.0 + drift_ppm * 1e-6));
}

TEST(SampleLateness, AnyOffsetBetweenTheClocksIsOnTime) {
  for (const int64_t offset : {int64_t{0}, kHourUs, -kHourUs, int64_t{1'700'000'000'000'000}}) {
    SampleLateness l;
    for (int64_t k = 0; k < 20000; ++k) {  // 4 s
      const int64_t arrival = kStartUs + k * kPeriodUs + kDelayUs;
      ASSERT_EQ(l.on_sample(kStartUs + k * kPeriodUs - offset, arrival), 0) << "offset " << offset << ", tick " << k;
    }
  }
}

TEST(SampleLateness, ADelayedSampleIsLateByItsExtraDelayAndOnlyIt) {
  SampleLateness l;
  std::mt19937 rng(3);
  std::uniform_int_distribution<int64_t> jitter(0, 40);
  for (int64_t k = 0; k < 10000; ++k) {
    const int64_t extra = (k % 1000 == 500) ? 3000 : jitter(rng);  // a 3 ms hold every 0.2 s
    const int64_t taken = kStartUs + k * kPeriodUs + kHourUs;
    const int64_t lateness = l.on_sample(taken, kStartUs + k * kPeriodUs + kDelayUs + extra);
    if (k < 1000) continue;  // the window has seen a prompt sample (jitter 0) by then
    // Against the window's best (jitter 0 within it: 5 000 draws of 41 values): exact.
    ASSERT_EQ(lateness, extra) << "tick " << k;
  }
}

TEST(SampleLateness, ClockDriftBothWaysShowsAtMostAsDriftTimesTheWindow) {
  for (const double ppm : {-200.0, -50.0, 50.0, 200.0}) {
    SampleLateness l;
    int64_t worst = 0;
    for (int64_t k = 0; k < 300000; ++k) {  // 60 s
      const int64_t arrival = kStartUs + k * kPeriodUs + kDelayUs;
      worst = std::max(worst, l.on_sample(taken_us(k, -kHourUs, ppm), arrival));
    }
    // A wall-clock age with a fixed offset would be off by ppm x 60 s (12 ms at 200 ppm).
    const auto bound = static_cast<int64_t>(std::abs(ppm) * 1e-6 * static_cast<double>(kWindowUs + kWindowUs / 10)) + 1;
    EXPECT_LE(worst, bound) << ppm << " ppm";
    // A fast producer's d only falls: the floor follows at once (1 us: the timeline's rounding).
    if (ppm > 0) {
      EXPECT_LE(worst, 1) << ppm << " ppm";
    }
  }
}

TEST(SampleLateness, AStepOfTheProducersTimelineIsForgottenAfterOneWindow) {
  // A forged sample stamped an hour ahead (or a producer whose timeline stepped for one sample):
  // the honest samples after it look late, for one window at most, then are on time again.
  SampleLateness l;
  int64_t k = 0;
  const auto arrival = [&] { return kStartUs + k * kPeriodUs + kDelayUs; };
  for (; k < 5000; ++k) ASSERT_EQ(l.on_sample(kStartUs + k * kPeriodUs, arrival()), 0);
  EXPECT_EQ(l.on_sample(kStartUs + k * kPeriodUs + kHourUs, arrival()), 0);  // below the floor: early
  ++k;
  const int64_t forged_at = arrival();
  int64_t last_late = 0;
  for (; k < 20000; ++k) {
    if (l.on_sample(kStartUs + k * kPeriodUs, arrival()) > 0) last_late = arrival();
  }
  EXPECT_GT(last_late, forged_at) << "the forged floor made honest samples late";
  EXPECT_LE(last_late - forged_at, kWindowUs + SampleLateness::kDefaultBlockUs);
}

TEST(SampleLateness, ABacklogReadAfterAConsumerStallIsLate) {
  SampleLateness l;
  int64_t k = 0;
  for (; k < 5000; ++k) ASSERT_EQ(l.on_sample(kStartUs + k * kPeriodUs, kStartUs + k * kPeriodUs + kDelayUs), 0);
  // The consumer sleeps 2 s (longer than the window), then reads the queued samples at once.
  const int64_t woke = kStartUs + k * kPeriodUs + 2'000'000;
  const int64_t first_queued = k;
  for (; k < first_queued + 10; ++k) {
    const int64_t expected = woke - (kStartUs + k * kPeriodUs + kDelayUs);
    EXPECT_EQ(l.on_sample(kStartUs + k * kPeriodUs, woke), expected) << "queued sample " << k - first_queued;
  }
}

TEST(SampleLateness, EveryBacklogSampleAfterAStallShorterThanTheWindowIsLateByWhatItWaited) {
  // Stalls of 0.15 to 0.95 s (a whole block or more, less than the window), at every phase of
  // the block boundaries, with the backlog read at 10 us a sample: each queued sample is late
  // by exactly the time it waited, the ones read after a block boundary too.
  for (int64_t stall_us = 150'000; stall_us < 1'000'000; stall_us += 70'000) {
    SampleLateness l;
    int64_t k = 0;
    for (; k < 5000; ++k) ASSERT_EQ(l.on_sample(kStartUs + k * kPeriodUs, kStartUs + k * kPeriodUs + kDelayUs), 0);
    const int64_t woke = kStartUs + k * kPeriodUs + kDelayUs + stall_us;
    int64_t read = woke;
    for (; kStartUs + k * kPeriodUs + kDelayUs < read; ++k, read += 10) {  // until the backlog is drained
      const int64_t waited = read - (kStartUs + k * kPeriodUs + kDelayUs);
      ASSERT_EQ(l.on_sample(kStartUs + k * kPeriodUs, read), waited) << "stall " << stall_us << " us, sample " << k;
    }
    for (const int64_t end = k + 5000; k < end; ++k) {  // on time again, on the same floor
      ASSERT_EQ(l.on_sample(kStartUs + k * kPeriodUs, kStartUs + k * kPeriodUs + kDelayUs), 0) << k;
    }
  }
}

TEST(SampleLateness, StallUponStallIsLateByAllOfItNotByTheLastOneOnly) {
  // A consumer that sleeps 0.5 s, reads 5 queued samples and sleeps again, never catching up:
  // the backlog grows by 0.5 s a round, and so must the lateness (it stopped at one window).
  SampleLateness l;
  int64_t k = 0;
  for (; k < 5000; ++k) ASSERT_EQ(l.on_sample(kStartUs + k * kPeriodUs, kStartUs + k * kPeriodUs + kDelayUs), 0);
  int64_t wake = kStartUs + k * kPeriodUs + kDelayUs;
  for (int round = 1; round <= 6; ++round) {
    wake += 500'000;
    for (int i = 0; i < 5; ++i, ++k) {
      const int64_t read = wake + 10 * i;
      ASSERT_EQ(l.on_sample(kStartUs + k * kPeriodUs, read), read - (kStartUs + k * kPeriodUs + kDelayUs))
          << "round " << round << ", sample " << i;
    }
  }
}

TEST(SampleLateness, ARestartedStreamIsMeasuredAgainstItsOwnTimeline) {
  SampleLateness l;
  for (int64_t k = 0; k < 1000; ++k) (void)l.on_sample(kStartUs + k * kPeriodUs, kStartUs + k * kPeriodUs + kDelayUs);
  l.restart();  // a new producer, its timeline an hour behind: without restart() all of it is late
  for (int64_t k = 1000; k < 2000; ++k) {
    ASSERT_EQ(l.on_sample(kStartUs + k * kPeriodUs - kHourUs, kStartUs + k * kPeriodUs + kDelayUs), 0);
  }
}

TEST(SampleLateness, AbsurdTimestampsSaturateInsteadOfOverflowing) {
  SampleLateness l;
  const int64_t lowest = std::numeric_limits<int64_t>::min();
  const int64_t highest = std::numeric_limits<int64_t>::max();
  EXPECT_EQ(l.on_sample(kStartUs, kStartUs + kDelayUs), 0);
  EXPECT_EQ(l.on_sample(lowest, kStartUs + kPeriodUs), highest - kDelayUs);  // d saturates at the top: late
  EXPECT_EQ(l.on_sample(highest, kStartUs + 2 * kPeriodUs), 0);              // d at the bottom: the floor follows
  // An honest sample against that floor: late by nearly all of int64, not wrapped to a small
  // or negative number.
  EXPECT_EQ(l.on_sample(kStartUs + 3 * kPeriodUs, kStartUs + 3 * kPeriodUs + kDelayUs),
            highest - (kStartUs + 2 * kPeriodUs - kDelayUs));
  // A consumer clock that went back (a caller's mistake) stays in its block, never out of the ring.
  EXPECT_GE(l.on_sample(kStartUs, 0), 0);
  EXPECT_GE(l.on_sample(kStartUs, -kHourUs), 0);
}

}  // namespace
}  // namespace lucid
