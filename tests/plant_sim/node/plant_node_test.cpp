// SPDX-License-Identifier: MIT
// The three process nodes close the loop on one in-memory bus, in lockstep: no UDP, no
// processes, a fake clock. The numbers must equal the in-process closed loop
// (tools/closed_loop.cpp), which shares the cores but none of the node, bus or protocol code.
#include "lucid/plant_sim/node/plant_node.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

#include "lucid/common/fake_bus.hpp"
#include "lucid/controller/node/controller_node.hpp"
#include "lucid/estimator/node/estimator_node.hpp"
#include "lucid/tools/closed_loop.hpp"

namespace lucid::plant_sim {
namespace {

SystemConfig lockstep_config(const std::string& mode, double duration_s) {
  SystemConfig c;
  c.plant_sim.clock = "lockstep";
  c.plant_sim.duration_s = duration_s;
  c.controller.mode = mode;
  // What scripts/sim sets for a lockstep simulation (autostart, no wall-clock ages).
  c.controller.autostart = true;
  c.controller.max_sample_age_s = 0.0;
  c.controller.estimate_wait_s = 0.25;
  return c;
}

struct Loop {
  explicit Loop(const SystemConfig& c)
      : intake(c, std::make_unique<FakeBus>(), channels.controller_request()),
        estimator(c, bus, channels),
        controller(c, bus, channels, intake),
        plant(c, bus, channels) {}
  FakeBus bus;
  Channels channels{"NODE_"};
  controller::RequestIntake intake;
  estimator::EstimatorNode estimator;
  controller::ControllerNode controller;
  PlantNode plant;
};

TEST(PlantNode, ThreeNodesOnAFakeBusCloseTheLoopWithTheInProcessNumbers) {
  constexpr double kSeconds = 1.0;
  double rms[2] = {0.0, 0.0};
  int i = 0;
  for (const char* mode : {"disabled", "full"}) {
    const SystemConfig c = lockstep_config(mode, kSeconds);
    Loop loop(c);
    ASSERT_EQ(loop.plant.run([] { return false; }), 0);
    const PlantMetrics& m = loop.plant.metrics();
    EXPECT_EQ(m.ticks, 5000);
    EXPECT_EQ(m.estimates_matched, m.ticks);
    EXPECT_EQ(m.lockstep_timeouts, 0);
    EXPECT_EQ(m.retries, 0);
    EXPECT_EQ(m.watchdog_zero_ticks, 0);
    EXPECT_EQ(loop.plant.gate().rejected(), 0);
    const auto commands = loop.bus.published<actuator_cmd_t>(loop.channels.command());
    ASSERT_EQ(commands.size(), 5000U);  // one per sample, none twice
    for (std::size_t k = 0; k < commands.size(); ++k) ASSERT_EQ(commands[k].seq, static_cast<int64_t>(k));

    SystemConfig in_process_config;
    in_process_config.plant_sim.duration_s = kSeconds;
    in_process_config.controller.mode = mode;
    const auto reference = tools::run_closed_loop(in_process_config);
    rms[i] = m.f_i.rms();
    EXPECT_NEAR(rms[i], reference.rms_f_i_n, 1e-9 * reference.rms_f_i_n) << mode;
    EXPECT_NEAR(m.estimate_error.rms(), reference.estimate_rmse_n, 1e-9 * reference.estimate_rmse_n) << mode;
    ++i;
  }
  const double ratio = rms[1] / rms[0];
  std::printf("fake-bus lockstep, %.0f s: rms f_i passive %.6g N, full %.6g N, ratio %.5f\n", kSeconds, rms[0], rms[1],
              ratio);
  EXPECT_LT(ratio, 0.005);  // 0.0032 measured: a regression of the law or the pairing shows here
}

TEST(PlantNode, WithoutAControllerTheFirstSampleTimesOutAndTheRunFails) {
  SystemConfig c = lockstep_config("full", 0.1);
  c.plant_sim.startup_timeout_s = 0.5;
  FakeBus bus;
  const Channels ch{"ALONE_"};
  PlantNode plant(c, bus, ch);
  EXPECT_EQ(plant.run([] { return false; }), 1);
  EXPECT_GE(bus.now_us(), 1000000 + 500000);                           // waited the startup timeout in fake time
  EXPECT_EQ(bus.published<sensor_sample_t>(ch.sensor()).size(), 10U);  // sample 0 and a resend every 50 ms
}

TEST(PlantNode, RealtimeTicksFollowTheBusClockAndCommandsActOneTickLate) {
  SystemConfig c = lockstep_config("full", 0.2);
  c.plant_sim.clock = "realtime";
  Loop loop(c);
  const int64_t start = loop.bus.now_us();
  ASSERT_EQ(loop.plant.run([] { return false; }), 0);
  const PlantMetrics& m = loop.plant.metrics();
  EXPECT_EQ(m.ticks, 1000);
  EXPECT_EQ(m.commands_late, 0);
  EXPECT_EQ(m.watchdog_zero_ticks, 0);
  // 1000 ticks of 200 us plus the 100 ms drain, in fake time.
  EXPECT_GE(loop.bus.now_us() - start, 999 * 200 + 100000);
  EXPECT_LT(loop.bus.now_us() - start, 1000 * 200 + 100000 + 1000);
}

TEST(PlantNode, SampleTimesFollowTheMonotonicClockWhenTheWallClockSteps) {
  SystemConfig c = lockstep_config("full", 0.2);
  c.plant_sim.clock = "realtime";
  Loop loop(c);
  const int64_t step_at = loop.bus.now_us() + 100000;
  bool stepped = false;
  ASSERT_EQ(loop.plant.run([&] {
    if (!stepped && loop.bus.now_us() >= step_at) {
      loop.bus.step_wall_us(-3'600'000'000);  // an NTP step, an hour back, mid-run
      stepped = true;
    }
    return false;
  }),
            0);
  ASSERT_TRUE(stepped);
  const auto samples = loop.bus.published<sensor_sample_t>(loop.channels.sensor());
  ASSERT_EQ(samples.size(), 1000U);
  EXPECT_EQ(samples[0].sample_utime, samples[0].utime);  // on the wall clock's epoch, until the step
  int steps_seen = 0;
  for (std::size_t k = 1; k < samples.size(); ++k) {
    // One period apart on the timeline, whatever the wall clock did; utime is the wall clock.
    ASSERT_EQ(samples[k].sample_utime - samples[k - 1].sample_utime, 200) << "sample " << k;
    steps_seen += samples[k].utime - samples[k - 1].utime < 0 ? 1 : 0;
  }
  EXPECT_EQ(steps_seen, 1);  // the step is there, in the publication times
}

}  // namespace
}  // namespace lucid::plant_sim
