// SPDX-License-Identifier: MIT
// EstimateStream: one estimate per new sample of the followed stream, the rules of
// docs/SAFETY.md for everything else, and the estimator node on a FakeBus answering exactly
// what the stream decides. The reference for the values is the estimator core stepped by hand.
#include "lucid/estimator/node/estimate_stream.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "lucid/common/fake_bus.hpp"
#include "lucid/estimator/estimate_message.hpp"
#include "lucid/estimator/node/estimator_node.hpp"
#include "lucid/plant_sim/sample_message.hpp"
#include "lucid/plant_sim/sim_setup.hpp"

namespace lucid::estimator {
namespace {

using Action = EstimateStream::Action;
constexpr int64_t kStream = 42;
constexpr int64_t kPeriodUs = 200;  // 5 kHz

/// Samples of a simulated bench at 5 kHz (a 2 N/s ramp of the commanded force).
std::vector<sensor_sample_t> bench_samples(const SystemConfig& c, int n) {
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  std::vector<sensor_sample_t> out;
  for (int k = 0; k < n; ++k) {
    sensor_sample_t s{};
    plant_sim::fill_sample(sim.measure(), s);
    s.seq = k;
    s.stream_id = kStream;
    s.sample_utime = 1000000 + k * kPeriodUs;
    out.push_back(s);
    sim.advance(2.0 * k / 5000.0);
  }
  return out;
}

TEST(EstimateStream, EveryNewSampleGetsTheCoresEstimateWithItsIdentity) {
  const SystemConfig c;
  const auto samples = bench_samples(c, 500);
  EstimateStream stream(c, /*source_id=*/9);
  auto reference = make_estimator(c);
  AnyOutput ref{};
  for (const auto& s : samples) {
    ASSERT_EQ(stream.on_sample(s, s.sample_utime, s.sample_utime + 5), Action::kNew);
    reference->step(core_sample(s), 1, ref);
    const estimate_t& e = stream.estimate();
    EXPECT_EQ(e.f_i, ref.f_i) << s.seq;
    EXPECT_EQ(e.status, static_cast<int32_t>(ref.status)) << s.seq;
    EXPECT_EQ(e.seq, s.seq);
    EXPECT_EQ(e.stream_id, kStream);
    EXPECT_EQ(e.source_id, 9);
    EXPECT_EQ(e.sample_utime, s.sample_utime);
    EXPECT_EQ(e.utime, s.sample_utime + 5);
  }
  EXPECT_EQ(stream.stats().estimates, 500);
  EXPECT_EQ(stream.refused_total(), 0);
}

TEST(EstimateStream, ARetryIsAnsweredFromTheCacheAndAForgedOneUnderTheSameSeqIsRefused) {
  const SystemConfig c;
  const auto samples = bench_samples(c, 3);
  EstimateStream stream(c, 9);
  for (const auto& s : samples) ASSERT_EQ(stream.on_sample(s, s.sample_utime, 0), Action::kNew);
  const estimate_t before = stream.estimate();
  EXPECT_EQ(stream.on_sample(samples[2], samples[2].sample_utime + 10, 77), Action::kRepeat);
  EXPECT_EQ(stream.estimate().f_i, before.f_i);
  EXPECT_EQ(stream.estimate().utime, 77);
  sensor_sample_t forged = samples[2];
  forged.sample_utime += 1;  // another sample under an answered seq
  EXPECT_EQ(stream.on_sample(forged, forged.sample_utime, 0), Action::kNone);
  EXPECT_EQ(stream.on_sample(samples[1], samples[2].sample_utime, 0), Action::kNone);  // older
  EXPECT_EQ(stream.stats().duplicates_answered, 1);
  EXPECT_EQ(stream.stats().refused, 1);
  EXPECT_EQ(stream.stats().estimates, 3);
}

TEST(EstimateStream, AnotherStreamAFutureSeqAndIdZeroAreRefusedWhileTheStreamLives) {
  const SystemConfig c;
  auto samples = bench_samples(c, 4);
  EstimateStream stream(c, 9);
  ASSERT_EQ(stream.on_sample(samples[0], 1000000, 0), Action::kNew);
  sensor_sample_t other = samples[1];
  other.stream_id = kStream + 1;
  EXPECT_EQ(stream.on_sample(other, 1000200, 0), Action::kNone);
  sensor_sample_t future = samples[1];
  future.seq = 100000;
  EXPECT_EQ(stream.on_sample(future, 1000200, 0), Action::kNone);
  sensor_sample_t anonymous = samples[1];
  anonymous.stream_id = 0;
  EXPECT_EQ(stream.on_sample(anonymous, 1000200, 0), Action::kNone);
  EXPECT_EQ(stream.refused_total(), 3);
  EXPECT_EQ(stream.on_sample(samples[1], 1000200, 0), Action::kNew);  // the real one still gets through
  EXPECT_EQ(stream.estimate().seq, 1);
}

TEST(EstimateStream, ASilentStreamIsReplacedAndTheFilterStartsAgain) {
  const SystemConfig c;
  const auto samples = bench_samples(c, 300);
  EstimateStream stream(c, 9);
  for (const auto& s : samples) ASSERT_EQ(stream.on_sample(s, s.sample_utime, 0), Action::kNew);
  EstimateStream fresh(c, 9);
  sensor_sample_t restarted = samples[0];
  restarted.stream_id = kStream + 1;
  const int64_t later = samples.back().sample_utime + static_cast<int64_t>(c.loop.stream_timeout_s * 1e6);
  restarted.sample_utime = later;
  ASSERT_EQ(stream.on_sample(restarted, later, 0), Action::kNew);
  ASSERT_EQ(fresh.on_sample(restarted, later, 0), Action::kNew);
  EXPECT_EQ(stream.estimate().f_i, fresh.estimate().f_i);  // nothing of the old stream is left
  EXPECT_EQ(stream.estimate().status, fresh.estimate().status);
  EXPECT_EQ(stream.stats().stream_restarts, 1);
}

TEST(EstimateStream, ASampleLaterThanStaleAfterIsMarkedStale) {
  SystemConfig c;
  c.estimator.stale_after_s = 0.001;
  auto samples = bench_samples(c, 3);
  samples[2].sample_utime = samples[1].sample_utime + 1001;
  EstimateStream stream(c, 9);
  for (int k = 0; k < 2; ++k) {
    ASSERT_EQ(stream.on_sample(samples[k], samples[k].sample_utime, 0), Action::kNew);
    EXPECT_EQ(stream.estimate().status & estimate_t::STATUS_STALE_INPUT, 0);
  }
  ASSERT_EQ(stream.on_sample(samples[2], samples[2].sample_utime, 0), Action::kNew);
  EXPECT_NE(stream.estimate().status & estimate_t::STATUS_STALE_INPUT, 0);
  EXPECT_EQ(stream.stats().stale, 1);
}

TEST(EstimatorNode, PublishesWhatTheStreamDecidesOnTheBusClock) {
  const SystemConfig c;
  const auto samples = bench_samples(c, 50);
  FakeBus bus;
  const Channels ch{"T_"};
  EstimatorNode node(c, bus, ch);
  EstimateStream reference(c, node.source_id());
  for (const auto& s : samples) bus.inject(ch.sensor(), s);
  bus.inject(ch.sensor(), samples.back());  // a retry: answered again
  node.spin_once(0);
  const auto out = bus.published<estimate_t>(ch.estimate());
  ASSERT_EQ(out.size(), samples.size() + 1);
  for (std::size_t k = 0; k < samples.size(); ++k) {
    ASSERT_EQ(reference.on_sample(samples[k], bus.now_us(), bus.wall_us()), Action::kNew);
    EXPECT_EQ(out[k].f_i, reference.estimate().f_i) << k;
    EXPECT_EQ(out[k].source_id, node.source_id());
    EXPECT_EQ(out[k].utime, bus.wall_us());
  }
  EXPECT_EQ(out.back().seq, samples.back().seq);
  EXPECT_FALSE(node.reported_silent());
  bus.handle_for(EstimatorNode::kSilentAfterUs + 1);  // the stream falls silent
  node.spin_once(0);
  EXPECT_TRUE(node.reported_silent());
  EXPECT_NE(node.summary().find("50 estimates"), std::string::npos) << node.summary();
}

}  // namespace
}  // namespace lucid::estimator
