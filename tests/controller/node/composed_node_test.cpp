// SPDX-License-Identifier: MIT
// ComposedNode (lucid-node): the estimator and the controller composed on one bus close the loop
// with a plant node in lockstep and give the in-process closed loop's numbers, as the separate
// nodes do (plant_node_test); a composition of nothing is refused. Over LCM, with in-process
// delivery, tests/system/composed_node_test.cpp runs the process.
#include "lucid/controller/node/composed_node.hpp"

#include <gtest/gtest.h>

#include <memory>

#include "lucid/common/config_error.hpp"
#include "lucid/common/fake_bus.hpp"
#include "lucid/plant_sim/node/plant_node.hpp"
#include "lucid/tools/closed_loop.hpp"

namespace lucid::controller {
namespace {

TEST(ComposedNode, EstimatorAndControllerInOneNodeCloseTheLoopWithTheInProcessNumbers) {
  SystemConfig c;
  c.plant_sim.clock = "lockstep";
  c.plant_sim.duration_s = 1.0;
  c.controller.mode = "full";
  c.controller.autostart = true;
  c.controller.max_sample_age_s = 0.0;
  c.controller.estimate_wait_s = 0.25;
  FakeBus bus;
  const Channels channels{"NODE_"};
  ComposedNode node(c, bus, channels, {true, true}, std::make_unique<FakeBus>());
  ASSERT_NE(node.controller(), nullptr);
  ASSERT_NE(node.estimator(), nullptr);
  EXPECT_EQ(node.parts_text(), "estimator + controller");
  plant_sim::PlantNode plant(c, bus, channels);
  ASSERT_EQ(plant.run([] { return false; }), 0);
  const plant_sim::PlantMetrics& m = plant.metrics();
  EXPECT_EQ(m.ticks, 5000);
  EXPECT_EQ(m.estimates_matched, m.ticks);
  EXPECT_EQ(m.lockstep_timeouts, 0);
  EXPECT_EQ(bus.published<estimate_t>(channels.estimate()).size(), 5000U);  // still on the bus
  SystemConfig reference_config;
  reference_config.plant_sim.duration_s = 1.0;
  reference_config.controller.mode = "full";
  const auto reference = tools::run_closed_loop(reference_config);
  EXPECT_NEAR(m.f_i.rms(), reference.rms_f_i_n, 1e-9 * reference.rms_f_i_n);
  EXPECT_NEAR(m.estimate_error.rms(), reference.estimate_rmse_n, 1e-9 * reference.estimate_rmse_n);
}

TEST(ComposedNode, ItsOwnLoopAnswersASampleWithOneEstimateAndOneCommand) {
  // The composed loop itself (spin_once, not a plant driving the bus): the estimate made in the
  // sample's dispatch answers it in the same round.
  SystemConfig c;
  c.controller.max_sample_age_s = 0.0;
  FakeBus bus;
  const Channels channels{"ONE_"};
  ComposedNode node(c, bus, channels, {true, true}, std::make_unique<FakeBus>());
  node.start();
  sensor_sample_t s{};
  s.seq = 0;
  s.stream_id = 5;
  s.sample_utime = 1000;
  s.valid = sensor_sample_t::X_R | sensor_sample_t::XD_R | sensor_sample_t::XDD_R | sensor_sample_t::F_R |
            sensor_sample_t::X_H | sensor_sample_t::XDD_H;
  s.fresh = s.valid;
  bus.inject(channels.sensor(), s);
  node.spin_once(0);
  const auto estimates = bus.published<estimate_t>(channels.estimate());
  const auto commands = bus.published<actuator_cmd_t>(channels.command());
  ASSERT_EQ(estimates.size(), 1U);
  ASSERT_EQ(commands.size(), 1U);
  EXPECT_EQ(estimates[0].seq, 0);
  EXPECT_EQ(commands[0].seq, 0);
  EXPECT_EQ(commands[0].stream_id, 5);
  EXPECT_EQ(commands[0].f_r, 0.0);  // DISABLED (no autostart): zero force
  EXPECT_EQ(commands[0].mode, actuator_cmd_t::MODE_DISABLED);
  node.run([] { return true; }, 0);  // stops the intake, publishes the final status
  EXPECT_FALSE(bus.published<controller_status_t>(channels.controller_status()).empty());
}

TEST(ComposedNode, OneNodeAloneIsThatNodesProcess) {
  SystemConfig c;
  FakeBus bus;
  ComposedNode estimator_only(c, bus, Channels{"A_"}, {true, false}, nullptr);
  EXPECT_EQ(estimator_only.controller(), nullptr);
  EXPECT_EQ(estimator_only.parts_text(), "estimator");
  ComposedNode controller_only(c, bus, Channels{"B_"}, {false, true}, std::make_unique<FakeBus>());
  EXPECT_EQ(controller_only.estimator(), nullptr);
  EXPECT_EQ(controller_only.parts_text(), "controller");
}

TEST(ComposedNode, NothingToRunIsRefusedSayingWhatToGive) {
  SystemConfig c;
  FakeBus bus;
  try {
    ComposedNode node(c, bus, Channels{}, {false, false}, nullptr);
    FAIL() << "an empty composition was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("give --estimator, --controller or both"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ComposedNode(c, bus, Channels{}, {false, true}, nullptr), ConfigError);
}

}  // namespace
}  // namespace lucid::controller
