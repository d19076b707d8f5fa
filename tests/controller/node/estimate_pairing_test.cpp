// SPDX-License-Identifier: MIT
// EstimatePairing against hand-written timelines: which sample is answered when, with which
// estimate, and what is refused (late, lost, duplicate, forged, a second estimator, a
// restarted stream).
#include "lucid/controller/node/estimate_pairing.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace lucid::controller {
namespace {

using EV = EstimatePairing::EstimateVerdict;
constexpr int64_t kStream = 11;
constexpr int64_t kEstimator = 22;
constexpr int64_t kWaitUs = 1000;

PairingConfig config() {
  PairingConfig c;
  c.wait_us = kWaitUs;
  c.estimator_silent_us = 100000;
  c.jump_margin_ticks = 50;
  c.bounds.max_estimate_n = 1000.0;
  c.bounds.max_estimate_step_n = 10.0;
  c.bounds.max_estimate_rate_n_per_s = 20000.0;
  c.bounds.max_speed_m_per_s = 10.0;
  c.bounds.max_acceleration_m_per_s2 = 2000.0;
  return c;
}

sensor_sample_t sample(int64_t seq) {
  sensor_sample_t s{};
  s.seq = seq;
  s.stream_id = kStream;
  s.sample_utime = 1000 + seq * 200;
  s.x_r = 0.001 * static_cast<double>(seq);
  return s;
}

estimate_t estimate(int64_t seq, double f_i = 0.5, int64_t source = kEstimator) {
  estimate_t e{};
  e.seq = seq;
  e.stream_id = kStream;
  e.source_id = source;
  e.sample_utime = 1000 + seq * 200;
  e.f_i = f_i;
  return e;
}

std::vector<int64_t> due(EstimatePairing& p) {
  std::vector<int64_t> out;
  EstimatePairing::Due d{};
  while (p.pop_due(d)) out.push_back(d.stored.sample.seq);
  return out;
}

TEST(EstimatePairing, ASampleWaitsForItsEstimateAndIsAnsweredWhenItArrives) {
  EstimatePairing p(config());
  p.on_new_sample(sample(0), 100, 0, 0);
  EXPECT_TRUE(due(p).empty());
  EXPECT_TRUE(p.waiting());
  EXPECT_EQ(p.deadline_us(), 100 + kWaitUs);
  EXPECT_EQ(p.on_estimate(estimate(0), kStream, 0, 300), EV::kStored);
  EXPECT_EQ(due(p), std::vector<int64_t>{0});
  bool mismatch = true;
  const estimate_t* e = p.estimate_for(p.sample(0).sample, mismatch);
  ASSERT_NE(e, nullptr);
  EXPECT_FALSE(mismatch);
  EXPECT_EQ(e->seq, 0);
}

TEST(EstimatePairing, AnEstimateThatCameFirstAnswersTheSampleAtOnce) {
  EstimatePairing p(config());
  p.on_new_sample(sample(0), 100, 0, 0);
  ASSERT_EQ(p.on_estimate(estimate(0), kStream, 0, 150), EV::kStored);
  (void)due(p);
  ASSERT_EQ(p.on_estimate(estimate(1), kStream, 0, 200), EV::kStored);  // one ahead: allowed
  p.on_new_sample(sample(1), 250, 0, 0);
  EXPECT_EQ(due(p), std::vector<int64_t>{1});
  EXPECT_FALSE(p.waiting());
}

TEST(EstimatePairing, ALateEstimateLatchesLostUntilTheEstimatorCatchesUp) {
  EstimatePairing p(config());
  p.on_new_sample(sample(0), 100, 0, 0);
  p.poll(100 + kWaitUs - 1);
  EXPECT_TRUE(due(p).empty());
  p.poll(100 + kWaitUs);
  EXPECT_EQ(due(p), std::vector<int64_t>{0});  // answered without it at the deadline
  EXPECT_TRUE(p.estimate_lost());
  p.on_new_sample(sample(1), 2000, 0, 0);
  EXPECT_EQ(due(p), std::vector<int64_t>{1});  // lost: no waiting
  ASSERT_EQ(p.on_estimate(estimate(0), kStream, 1, 2100), EV::kStored);
  EXPECT_TRUE(p.estimate_lost());  // still behind the newest sample
  ASSERT_EQ(p.on_estimate(estimate(1), kStream, 1, 2200), EV::kStored);
  EXPECT_FALSE(p.estimate_lost());  // caught up
  p.on_new_sample(sample(2), 2300, 0, 0);
  EXPECT_TRUE(p.waiting());
}

TEST(EstimatePairing, TheNextSampleAnswersTheWaitingOneFirst) {
  EstimatePairing p(config());
  p.on_new_sample(sample(0), 100, 0, 0);
  p.on_new_sample(sample(1), 300, 0, 0);
  EXPECT_EQ(due(p), (std::vector<int64_t>{0, 1}));  // 0 late, then 1 at once (the estimator is behind)
}

TEST(EstimatePairing, TheFreshestEstimateAtOrBeforeTheSampleIsUsedNeverANewerOne) {
  EstimatePairing p(config());
  ASSERT_EQ(p.on_estimate(estimate(3), kStream, 5, 100), EV::kStored);
  bool mismatch = false;
  const estimate_t* e = p.estimate_for(sample(5), mismatch);
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->seq, 3);
  EXPECT_EQ(p.estimate_for(sample(2), mismatch), nullptr);  // only newer ones exist
  EXPECT_FALSE(mismatch);
  sensor_sample_t other = sample(3);
  other.sample_utime += 1;  // another sample under seq 3
  EXPECT_EQ(p.estimate_for(other, mismatch), nullptr);
  EXPECT_TRUE(mismatch);
}

TEST(EstimatePairing, RetriesAreRepeatsAndDifferentValuesUnderOneSeqAreConflicts) {
  EstimatePairing p(config());
  p.on_new_sample(sample(0), 100, 0, 0);
  EXPECT_EQ(p.on_repeated_sample(sample(0)), EstimatePairing::Repeat::kRetry);
  sensor_sample_t forged = sample(0);
  forged.x_r = 1.0;
  EXPECT_EQ(p.on_repeated_sample(forged), EstimatePairing::Repeat::kConflict);
  ASSERT_EQ(p.on_estimate(estimate(0, 0.5), kStream, 0, 200), EV::kStored);
  EXPECT_EQ(p.on_estimate(estimate(0, 0.5), kStream, 0, 210), EV::kNewestAgain);
  EXPECT_EQ(p.on_estimate(estimate(0, 0.6), kStream, 0, 220), EV::kConflict);
  EXPECT_EQ(p.conflicts(), 1);
  EXPECT_EQ(p.last_conflict_us(), 220);
}

TEST(EstimatePairing, ASecondEstimatorIsAConflictWhileTheFirstLivesAndTakesOverAfterItsSilence) {
  EstimatePairing p(config());
  ASSERT_EQ(p.on_estimate(estimate(0), kStream, 0, 100), EV::kStored);
  EXPECT_EQ(p.on_estimate(estimate(1, 0.5, kEstimator + 1), kStream, 1, 200), EV::kConflict);
  EXPECT_EQ(p.estimator_id(), kEstimator);
  EXPECT_EQ(p.on_estimate(estimate(2, 0.5, kEstimator + 1), kStream, 2, 100 + 100000), EV::kStored);
  EXPECT_EQ(p.estimator_id(), kEstimator + 1);
}

TEST(EstimatePairing, ForeignFarAheadMalformedAndImplausibleEstimatesAreRefused) {
  EstimatePairing p(config());
  estimate_t foreign = estimate(0);
  foreign.stream_id = kStream + 1;
  EXPECT_EQ(p.on_estimate(foreign, kStream, 0, 100), EV::kRejected);
  EXPECT_EQ(p.on_estimate(estimate(0), 0, 0, 100), EV::kRejected);                // no stream followed yet
  EXPECT_EQ(p.on_estimate(estimate(51), kStream, 0, 100), EV::kRejected);         // beyond the jump margin
  EXPECT_EQ(p.on_estimate(estimate(0, 0.5, 0), kStream, 0, 100), EV::kRejected);  // no source id
  EXPECT_EQ(p.on_estimate(estimate(0, 1e4), kStream, 0, 100), EV::kImplausible);
  EXPECT_EQ(p.implausible_seq(), 0);
  ASSERT_EQ(p.on_estimate(estimate(0, 0.5), kStream, 0, 100), EV::kStored);
  EXPECT_EQ(p.on_estimate(estimate(1, 0.5 + 10.5), kStream, 1, 300), EV::kImplausible);  // > 10 N in one tick
  EXPECT_EQ(p.on_estimate(estimate(2, 0.5 + 19.0), kStream, 2, 500), EV::kStored);       // 19 N in two ticks
}

TEST(EstimatePairing, AWaitingSampleIsAnsweredWithItsOwnDataWhenANewOneTakesItsRingSlot) {
  EstimatePairing p(config());
  p.on_new_sample(sample(5), 100, 0, 0);  // waits for its estimate
  const int64_t same_slot = 5 + static_cast<int64_t>(EstimatePairing::kRing);
  p.on_new_sample(sample(same_slot), 300, 0, 0);
  EstimatePairing::Due d{};
  ASSERT_TRUE(p.pop_due(d));
  EXPECT_EQ(d.stored.sample.seq, 5);
  EXPECT_EQ(d.stored.sample.x_r, sample(5).x_r);  // not the newer sample's values
  ASSERT_TRUE(p.pop_due(d));
  EXPECT_EQ(d.stored.sample.seq, same_slot);
}

TEST(EstimatePairing, UndrainedDueSamplesAreDroppedAndCountedNeverOverwritten) {
  PairingConfig c = config();
  c.wait_us = 0;  // every sample due at once
  EstimatePairing p(c);
  for (int64_t k = 0; k < 3; ++k) p.on_new_sample(sample(k), 100, 0, 0);  // no drain in between
  EXPECT_EQ(due(p), (std::vector<int64_t>{0, 1}));
  EXPECT_EQ(p.due_overflows(), 1);
}

TEST(EstimatePairing, ARestartForgetsTheOldStream) {
  EstimatePairing p(config());
  p.on_new_sample(sample(0), 100, 0, 0);
  ASSERT_EQ(p.on_estimate(estimate(0), kStream, 0, 150), EV::kStored);
  p.on_new_sample(sample(1), 200, 0, 0);
  p.restart();
  EXPECT_FALSE(p.waiting());
  EXPECT_TRUE(due(p).empty());
  bool mismatch = false;
  EXPECT_EQ(p.estimate_for(sample(0), mismatch), nullptr);
  EXPECT_EQ(p.estimates().received(), 0);
}

}  // namespace
}  // namespace lucid::controller
