// SPDX-License-Identifier: MIT
// EstimateStream: one estimate per new sample of the followed stream, the rules of
// docs/SAFETY.md for everything else, and the estimator node on a FakeBus answering exactly
// what the stream decides. The reference for the values is the estimator core stepped by hand.
#include "lucid/estimator/node/estimate_stream.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/controller_status_t.hpp>
#include <string>
#include <vector>

#include "lucid/common/fake_bus.hpp"
#include "lucid/estimator/estimate_message.hpp"
#include "lucid/estimator/node/estimator_node.hpp"
#include "lucid/plant_sim/sample_message.hpp"
#include "lucid/plant_sim/sim_setup.hpp"
#include "testing/request_key.hpp"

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

// The live tare (issue 12): an estimator_request_t on ESTIMATOR_REQUEST, answered on
// ESTIMATOR_STATUS when taken or refused and again when the tare ends.
struct TareNode {
  static SystemConfig config() {
    SystemConfig c;
    c.estimator.model = "agnostic";
    c.controller.signal_source = "sensor";
    c.calibration.rest_s = 1.0;
    c.calibration.rest_force_n = 3.0;
    return c;
  }
  explicit TareNode(const SystemConfig& c = config()) : node(c, bus, ch, testing::throwaway_key().key) {}
  /// `n` samples of the robot at rest (pushing 10 N on a sensor with an unknown offset).
  void rest(int n, double xd_r = 0.0) {
    for (int k = 0; k < n; ++k, ++seq) {
      sensor_sample_t s{};
      const uint32_t bits = sensor_bit::kXr | sensor_bit::kXdR | sensor_bit::kXddR | sensor_bit::kFr;
      plant_sim::fill_sample({0.01, xd_r, 0.0, 10.0, 0.0, 0.0, 0.0, 0.0, bits, bits}, s);
      s.seq = seq;
      s.stream_id = kStream;
      s.sample_utime = 1000000 + seq * kPeriodUs;
      bus.inject(ch.sensor(), s);
    }
    drain();
  }
  /// Handles everything queued (a batch per call; the bus also loops back what is published).
  void drain() {
    while (bus.handle_for(0) > 0) {
    }
    node.spin_once(0);
  }
  /// The controller's status, as lucid-controller publishes it at 10 Hz.
  void controller(int8_t mode) {
    controller_status_t st{};
    st.utime = bus.wall_us();
    st.mode = mode;
    bus.inject(ch.controller_status(), st);
    drain();
  }
  estimator_status_t request(int64_t id, double tare_s = 0.1, int64_t clock_off_us = 0, int8_t kind = 1,
                             bool controller_disarmed = true) {
    if (controller_disarmed) controller(actuator_cmd_t::MODE_DISABLED);
    bus.advance_us(150000);  // requests are rate limited (5/s, burst 5); < 500 ms: no stream takeover
    estimator_request_t r{};
    r.utime = bus.wall_us() + clock_off_us;
    r.session_id = 7;
    r.request_id = id;
    r.kind = kind;
    r.tare_s = tare_s;
    return send(testing::signed_request(r, ch.estimator_request()));
  }
  /// `r` as it is (signed or not); the last status after it.
  estimator_status_t send(const estimator_request_t& r) {
    bus.inject(ch.estimator_request(), r);
    drain();
    const auto st = bus.published<estimator_status_t>(ch.estimator_status());
    return st.empty() ? estimator_status_t{} : st.back();
  }
  [[nodiscard]] double f_i() const { return bus.published<estimate_t>(ch.estimate()).back().f_i; }
  FakeBus bus;
  const Channels ch{"T_"};
  EstimatorNode node;
  int64_t seq = 0;
};

TEST(EstimatorNode, ALiveTareRequestIsAnsweredRunsOverRestSamplesAndReportsItsEnd) {
  TareNode t;
  t.rest(1000);
  EXPECT_NEAR(t.f_i(), 10.0, 0.1);
  const auto taken = t.request(100, 0.1);  // 500 samples at 5 kHz
  EXPECT_TRUE(taken.accepted) << taken.reason;
  EXPECT_EQ(taken.tare, estimator_status_t::TARE_RUNNING);
  EXPECT_EQ(taken.request_id, 100);
  EXPECT_EQ(taken.session_id, 7);
  EXPECT_EQ(taken.source_id, t.node.source_id());
  const auto busy = t.request(101, 0.1);
  EXPECT_FALSE(busy.accepted);
  EXPECT_NE(busy.reason.find("a tare is running"), std::string::npos) << busy.reason;
  t.rest(500);
  const auto done = t.node.status();
  EXPECT_TRUE(done.accepted);
  EXPECT_EQ(done.request_id, 100);
  EXPECT_EQ(done.tare, estimator_status_t::TARE_DONE) << done.reason;
  EXPECT_NEAR(done.tare_correction_n, -7.0, 0.1);
  EXPECT_EQ(done.offset_std_n, TareNode::config().calibration.tare_offset_std_n);
  t.rest(2500);  // the correction fades in over estimator.tare_ramp_s
  EXPECT_NEAR(t.f_i(), 3.0, 0.1);
  // The client re-sends until answered: the same id gets the last answer again, no new tare.
  const auto again = t.request(100, 0.1);
  EXPECT_TRUE(again.accepted);
  EXPECT_EQ(again.tare, estimator_status_t::TARE_DONE);
  EXPECT_NE(again.reason.find("tare done"), std::string::npos) << again.reason;  // not the busy refusal
  // A new tare while the robot moves fails; the first correction holds.
  ASSERT_TRUE(t.request(102, 0.1).accepted);
  t.rest(10);
  t.rest(1, 0.05);
  EXPECT_EQ(t.node.status().tare, estimator_status_t::TARE_MOVED);
  EXPECT_EQ(t.node.status().request_id, 102);
  t.rest(10);
  EXPECT_NEAR(t.f_i(), 3.0, 0.1);
}

TEST(EstimatorNode, ASecondTareDuringTheFirstsRampFadesFromWhatIsOnTheOutput) {
  TareNode t;
  t.rest(1000);
  ASSERT_TRUE(t.request(1, 0.1).accepted);
  t.rest(500);
  ASSERT_EQ(t.node.status().tare, estimator_status_t::TARE_DONE);
  t.rest(300);  // 12 % into the 2500-sample ramp
  ASSERT_TRUE(t.request(2, 0.1).accepted);
  t.rest(600);
  ASSERT_EQ(t.node.status().tare, estimator_status_t::TARE_DONE);
  const auto out = t.bus.published<estimate_t>(t.ch.estimate());
  double largest_step = 0.0;
  for (std::size_t k = 1000; k < out.size(); ++k)
    largest_step = std::max(largest_step, std::fabs(out[k].f_i - out[k - 1].f_i));
  EXPECT_LT(largest_step, 0.05) << "a step in the estimate";
}

TEST(EstimatorNode, ATareIsTakenOnlyWhileTheControllerExertsNoForceAndCancelledWhenItStarts) {
  TareNode t;
  t.rest(1000);
  const auto unseen = t.request(1, 0.1, 0, 1, false);
  EXPECT_FALSE(unseen.accepted);
  EXPECT_NE(unseen.reason.find("no CONTROLLER_STATUS"), std::string::npos) << unseen.reason;
  t.controller(actuator_cmd_t::MODE_FULL);
  const auto running = t.request(2, 0.1);  // a DISABLED status now cannot outvote the FULL one
  EXPECT_FALSE(running.accepted);
  EXPECT_NE(running.reason.find("the controller is running"), std::string::npos) << running.reason;
  t.bus.advance_us(1100000);  // the FULL status is over a second old
  t.rest(10);                 // the stream resynchronises after the silence (the filter restarts) here
  ASSERT_TRUE(t.request(3, 0.1).accepted);
  t.rest(100);
  t.controller(actuator_cmd_t::MODE_FF);  // the controller starts during the tare
  EXPECT_EQ(t.node.status().tare, estimator_status_t::TARE_CANCELLED);
  EXPECT_EQ(t.node.status().request_id, 3);
  t.rest(1000);
  EXPECT_NEAR(t.f_i(), 10.0, 0.1);  // no correction
}

TEST(EstimatorNode, TheTrackedOffsetSurvivesARestartOfTheStream) {
  SystemConfig c = TareNode::config();
  c.calibration.offset_tracking = true;
  c.calibration.interaction_mean_n = 0.0;
  c.calibration.interaction_noise_n2_s = 60.0;
  c.calibration.offset_forget_s = 30.0;
  TareNode t(c);
  t.rest(5000 * 4);  // 4 s pushing 10 N: the tracker takes part of it as this session's offset
  const double before = t.f_i();
  EXPECT_LT(before, 10.0 - 2.0);
  t.bus.advance_us(1100000);  // silence: the stream resynchronises and the filter restarts
  t.rest(1000);
  EXPECT_NEAR(t.f_i(), before, 0.3) << "the offset of the session is kept, not learnt again";
}

TEST(EstimatorNode, ARequestFloodIsDroppedBeforeAnyWork) {
  TareNode t;
  t.rest(10);
  t.controller(actuator_cmd_t::MODE_DISABLED);
  for (int k = 0; k < 100; ++k) {
    estimator_request_t r{};
    r.utime = t.bus.wall_us();
    r.session_id = 9;
    r.request_id = 1000 + k;
    r.kind = 9;  // refused, were it handled
    t.bus.inject(t.ch.estimator_request(), r);
  }
  t.drain();
  EXPECT_EQ(t.bus.published<estimator_status_t>(t.ch.estimator_status()).size(), 5U);  // the burst
  EXPECT_EQ(t.node.requests_dropped(), 95);
}

TEST(EstimatorNode, ATareRequestWithoutTheOperatorsKeyOrReplayedIsRefusedAndCounted) {
  TareNode t;
  t.rest(100);
  const auto fresh = [&] {  // a disarmed controller just heard, a request stamped now
    t.controller(actuator_cmd_t::MODE_DISABLED);
    t.bus.advance_us(300000);  // the rate limit: 5/s
    estimator_request_t r{};
    r.utime = t.bus.wall_us();
    r.session_id = 8;
    r.request_id = 1;
    r.kind = estimator_request_t::KIND_TARE;
    r.tare_s = 0.1;
    return r;
  };
  auto st = t.send(fresh());  // unsigned: what a stranger holding only the message types sends
  EXPECT_FALSE(st.accepted);
  EXPECT_NE(st.reason.find("unauthenticated: auth_mac is all zero"), std::string::npos) << st.reason;
  st = t.send(testing::signed_request(fresh(), t.ch.estimator_request(), generate_key()));  // another key
  EXPECT_NE(st.reason.find("does not verify"), std::string::npos) << st.reason;
  st = t.send(testing::signed_request(fresh(), "OTHER_BENCH_ESTIMATOR_REQUEST"));  // signed for another channel
  EXPECT_NE(st.reason.find("does not verify"), std::string::npos) << st.reason;
  EXPECT_EQ(st.requests_unauthenticated, 3);
  EXPECT_EQ(t.node.status().tare, estimator_status_t::TARE_NONE);
  const estimator_request_t good = testing::signed_request(fresh(), t.ch.estimator_request());
  st = t.send(good);
  EXPECT_TRUE(st.accepted) << st.reason;
  t.bus.advance_us(300000);
  st = t.send(good);  // the same bytes again
  EXPECT_FALSE(st.accepted);
  EXPECT_NE(st.reason.find("replayed: auth_counter"), std::string::npos) << st.reason;
  EXPECT_EQ(st.requests_replayed, 1);
  EXPECT_EQ(st.requests_unauthenticated, 3);
}

TEST(EstimatorNode, ATareRequestThatIsLateReplayedAbsurdOrForAModelWithoutATareIsRefused) {
  TareNode t;
  t.rest(100);
  const auto refused = [&](const estimator_status_t& st, const std::string& why) {
    EXPECT_FALSE(st.accepted) << why;
    EXPECT_NE(st.reason.find(why), std::string::npos) << st.reason;
  };
  refused(t.request(10, 0.1, -5000000), "this clock");  // 5 s old
  refused(t.request(20, 0.1, 5000000), "this clock");   // 5 s ahead
  refused(t.request(21, 0.1, std::numeric_limits<int64_t>::min() / 2), "this clock");
  refused(t.request(11, 0.1, 0, 9), "kind 9");
  refused(t.request(12, 50.0), "tare_s = 50");
  refused(t.request(13, std::nan("")), "tare_s = nan");
  // Refused by the clock, 20 and 21 did not count as this session's ids; 13 did.
  refused(t.request(5, 0.1), "not above this session's last, 13");  // an old id: a replay
  EXPECT_EQ(t.node.status().tare, estimator_status_t::TARE_NONE);
  SystemConfig no_rest = TareNode::config();
  no_rest.calibration.rest_s = 0.0;
  TareNode without(no_rest);
  without.rest(10);
  refused(without.request(1), "no rest period");
  TareNode bench(SystemConfig{});  // the bench model: no tare
  bench.rest(10);
  const auto st = bench.request(1);
  refused(st, "has no tare");
  EXPECT_EQ(st.tare, estimator_status_t::TARE_UNSUPPORTED);
}

}  // namespace
}  // namespace lucid::estimator
