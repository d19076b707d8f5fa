// SPDX-License-Identifier: MIT
// The controller node on a FakeBus with a fake clock: one command per sample with its
// estimate, the wait deadline, the sample timeout, a second stream, and lockstep retries
// answered without a second step. The supervisor's own rules are tested in supervisor_test.
#include "lucid/controller/node/controller_node.hpp"

#include <gtest/gtest.h>

#include <memory>

#include "lucid/common/fake_bus.hpp"

namespace lucid::controller {
namespace {

constexpr int64_t kStream = 5;
constexpr int64_t kEstimator = 6;

SystemConfig config() {
  SystemConfig c;
  c.controller.autostart = true;
  c.controller.mode = "full";
  c.controller.max_sample_age_s = 0.0;
  c.controller.estimate_wait_s = 0.001;
  return c;
}

sensor_sample_t sample(int64_t seq, int64_t stream = kStream) {
  sensor_sample_t s{};
  s.seq = seq;
  s.stream_id = stream;
  s.sample_utime = 1000 + seq * 200;
  s.valid = sensor_sample_t::X_R | sensor_sample_t::XD_R | sensor_sample_t::XDD_R | sensor_sample_t::F_R |
            sensor_sample_t::XDD_H;
  s.fresh = s.valid;
  return s;
}

estimate_t estimate(int64_t seq) {
  estimate_t e{};
  e.seq = seq;
  e.stream_id = kStream;
  e.source_id = kEstimator;
  e.sample_utime = 1000 + seq * 200;
  e.f_i = 0.1;
  e.var_f_i = 1e-4;
  return e;
}

struct Fixture {
  Fixture() : intake(config(), std::make_unique<FakeBus>(), ch.controller_request()), node(config(), bus, ch, intake) {}
  FakeBus bus;
  Channels ch{"C_"};
  RequestIntake intake;
  ControllerNode node;
  /// Samples [from, to) with their estimates, one loop round each.
  void feed(int64_t from, int64_t to) {
    for (int64_t k = from; k < to; ++k) {
      bus.inject(ch.sensor(), sample(k));
      bus.inject(ch.estimate(), estimate(k));
      node.spin_once();
    }
  }
  std::vector<actuator_cmd_t> commands() const { return bus.published<actuator_cmd_t>(ch.command()); }
  controller_status_t status() const {
    const auto all = bus.published<controller_status_t>(ch.controller_status());
    return all.empty() ? controller_status_t{} : all.back();
  }
};

TEST(ControllerNode, AnswersEverySampleOnceWithItsEstimateAndTheFollowedIdentities) {
  Fixture f;
  f.feed(0, 100);
  const auto cmds = f.commands();
  ASSERT_EQ(cmds.size(), 100U);
  for (std::size_t k = 0; k < cmds.size(); ++k) {
    EXPECT_EQ(cmds[k].seq, static_cast<int64_t>(k));
    EXPECT_EQ(cmds[k].stream_id, kStream);
    EXPECT_EQ(cmds[k].source_id, f.node.source_id());
  }
  f.node.publish_status();
  EXPECT_EQ(f.status().estimator_id, kEstimator);
  EXPECT_EQ(f.status().stream_id, kStream);
  EXPECT_EQ(f.status().estimate_stale, 0);  // every answer had its estimate
  EXPECT_EQ(f.status().commands, 100);
}

TEST(ControllerNode, ASampleWithoutItsEstimateIsAnsweredAtTheWaitDeadlineInFakeTime) {
  Fixture f;
  const int64_t start = f.bus.now_us();
  f.bus.inject(f.ch.sensor(), sample(0));
  f.node.spin_once();  // receives the sample: it waits for its estimate
  EXPECT_TRUE(f.commands().empty());
  while (f.commands().empty() && f.bus.now_us() - start < 100000) f.node.spin_once();
  ASSERT_EQ(f.commands().size(), 1U);
  EXPECT_GE(f.bus.now_us() - start, 1000);  // controller.estimate_wait_s
  EXPECT_LT(f.bus.now_us() - start, 6000);
  f.bus.inject(f.ch.sensor(), sample(1));
  f.node.spin_once();
  EXPECT_EQ(f.commands().size(), 2U);  // the estimator is behind: no waiting now
}

TEST(ControllerNode, ALockstepRetryGetsTheSameCommandAgainWithoutANewStep) {
  Fixture f;
  f.bus.inject(f.ch.sensor(), sample(0));
  f.bus.inject(f.ch.estimate(), estimate(0));
  f.node.spin_once();
  f.bus.inject(f.ch.sensor(), sample(0));
  f.bus.inject(f.ch.estimate(), estimate(0));
  f.node.spin_once();
  const auto cmds = f.commands();
  ASSERT_EQ(cmds.size(), 3U);  // the answer, then once for the repeated sample and once for the estimate
  for (const auto& c : cmds) {
    EXPECT_EQ(c.seq, 0);
    EXPECT_EQ(c.f_r, cmds[0].f_r);
    EXPECT_EQ(c.flags, cmds[0].flags);
  }
  f.node.publish_status();
  EXPECT_EQ(f.status().commands, 1);  // one step
}

TEST(ControllerNode, ASilentStreamIsReportedLostAfterTheSampleTimeout) {
  Fixture f;
  f.feed(0, 10);
  f.node.publish_status();
  EXPECT_FALSE(f.status().sample_lost);
  const int64_t quiet_from = f.bus.now_us();
  while (f.bus.now_us() - quiet_from < 2 * static_cast<int64_t>(config().controller.sample_timeout_s * 1e6)) {
    f.node.spin_once();
  }
  f.node.publish_status();
  EXPECT_TRUE(f.status().sample_lost);
}

TEST(ControllerNode, ASecondStreamIsAConflictAndTheNextCommandIsZero) {
  Fixture f;
  f.feed(0, 10);
  f.bus.inject(f.ch.sensor(), sample(10, kStream + 1));
  f.bus.inject(f.ch.sensor(), sample(10));
  f.bus.inject(f.ch.estimate(), estimate(10));
  f.node.spin_once();
  const auto cmds = f.commands();
  ASSERT_EQ(cmds.size(), 11U);  // the foreign sample got no answer
  EXPECT_EQ(cmds.back().f_r, 0.0);
  f.node.publish_status();
  EXPECT_EQ(f.status().stream_conflicts, 1);
  f.feed(11, 30);
  // The summary counts one safe stop, however many ticks it holds the drive at zero.
  const std::string json = f.node.summary_json();
  EXPECT_NE(json.find("\"safe_stops\": 1,"), std::string::npos) << json;
  EXPECT_NE(json.find("\"fault_ticks\": 20,"), std::string::npos) << json;
}

TEST(ControllerNode, ALateSampleFaultsWithoutClockSyncAndAWallClockStepChangesNothing) {
  // The strict hardware check (1 ms) on: the producer's timeline (sample(): 1 000 us + seq
  // periods) is 54 years from this host's wall clock, and the wall clock steps by an hour each
  // way mid-run. Only a sample that really arrives late may fault.
  SystemConfig c = config();
  c.controller.max_sample_age_s = 0.001;
  FakeBus bus;
  Channels ch{"C_"};
  RequestIntake intake(c, std::make_unique<FakeBus>(), ch.controller_request());
  ControllerNode node(c, bus, ch, intake);
  const auto status = [&] {
    node.publish_status();
    return bus.published<controller_status_t>(ch.controller_status()).back();
  };
  const auto feed = [&](int64_t from, int64_t to, int64_t held_seq, int64_t held_us) {
    for (int64_t k = from; k < to; ++k) {
      bus.advance_us(200 + (k == held_seq ? held_us : 0));  // a real-time producer, one sample a period
      bus.inject(ch.sensor(), sample(k));
      bus.inject(ch.estimate(), estimate(k));
      node.spin_once();
    }
  };
  feed(0, 2500, -1, 0);  // 0.5 s: armed and running
  EXPECT_EQ(static_cast<int>(status().mode), actuator_cmd_t::MODE_FULL);
  bus.step_wall_us(3'600'000'000);
  feed(2500, 5000, -1, 0);
  bus.step_wall_us(-7'200'000'000);
  feed(5000, 7500, -1, 0);
  EXPECT_EQ(static_cast<int>(status().mode), actuator_cmd_t::MODE_FULL);
  EXPECT_EQ(status().faults, 0);
  feed(7500, 7510, 7505, 3000);  // 7505 arrives 3 ms late (and the rest with it)
  EXPECT_EQ(static_cast<int>(status().mode), actuator_cmd_t::MODE_FAULT);
  EXPECT_NE(status().faults & controller_status_t::FAULT_SAMPLE_STALE, 0);

  // A producer that restarts (silent past loop.stream_timeout_s, then a new stream) is measured
  // on its own timeline, an hour behind the old one: the new supervisor runs, nothing is late.
  bus.advance_us(700000);
  for (int64_t k = 0; k < 2500; ++k) {
    bus.advance_us(200);
    sensor_sample_t s = sample(k, kStream + 1);
    s.sample_utime -= 3'600'000'000;
    estimate_t e = estimate(k);
    e.stream_id = kStream + 1;
    e.sample_utime = s.sample_utime;
    bus.inject(ch.sensor(), s);
    bus.inject(ch.estimate(), e);
    node.spin_once();
  }
  EXPECT_EQ(status().stream_id, kStream + 1);
  EXPECT_EQ(static_cast<int>(status().mode), actuator_cmd_t::MODE_FULL);
  EXPECT_EQ(status().faults, 0);
}

}  // namespace
}  // namespace lucid::controller
