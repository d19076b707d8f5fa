// SPDX-License-Identifier: MIT
// The board's CONFIG check against the host: its ranges are the host's parameter tables', the
// bench configuration passes, every field refuses NaN and a value past its range (naming the
// field), unstable gains are refused by mode where the host's own discrete check (an
// independent eigenvalue computation) also calls them unstable, and a refused CONFIG leaves the
// one in force.
#include "lucid/board/config_check.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "lucid/controller/setup.hpp"
#include "lucid/controller/stability.hpp"
#include "lucid/hw_bridge/config_payload.hpp"

namespace lucid::board {
namespace {

/// The host key of each CONFIG field, in visit order ("" for loop_mode: a choice, not a number).
const std::vector<std::string> kHostKeys = {"robot.mass_kg",
                                            "human.mass_kg",
                                            "coupling.stiffness_n_per_m",
                                            "coupling.damping_n_s_per_m",
                                            "loop.rate_hz",
                                            "actuator.force_limit_n",
                                            "controller.fault_ramp_s",
                                            "controller.mode_ramp_s",
                                            "board.heartbeat_timeout_s",
                                            "actuator.command_timeout_s",
                                            "controller.kp_acc_kg",
                                            "controller.ki_acc_n_s_per_m",
                                            "controller.kp_force",
                                            "controller.kd_force_s",
                                            "estimator.position_std_m",
                                            "estimator.velocity_std_m_per_s",
                                            "estimator.acceleration_std_m_per_s2",
                                            "estimator.human_force_rate_std_n_per_s",
                                            "estimator.acceleration_process_std_m_per_s2",
                                            "estimator.initial_force_std_n",
                                            "controller.max_estimate_n",
                                            "controller.max_speed_m_per_s",
                                            "controller.max_acceleration_m_per_s2",
                                            "board.loop",
                                            "board.telemetry_decimation"};

/// Sets field `index` (visit order) of a CONFIG to `value`.
struct SetField {
  std::size_t index;
  double value;
  std::size_t at = 0;
  template <class T>
  void operator()(T& v) {
    if (at++ == index) v = static_cast<T>(value);
  }
};

link::ConfigPayload bench() { return hw_bridge::config_payload(SystemConfig{}); }

TEST(ConfigCheck, TheBoardsRangesAreTheHostsParameterTables) {
  ASSERT_EQ(kHostKeys.size(), kConfigFields);
  SystemConfig c;
  const ConfigSchema schema(c);
  for (std::size_t i = 0; i < kConfigFields; ++i) {
    const ConfigEntry* e = schema.find(kHostKeys[i]);
    ASSERT_NE(e, nullptr) << kHostKeys[i];
    const FieldRange& r = kConfigRanges[i];
    if (e->kind == ConfigKind::kNumber) {
      EXPECT_EQ(params::allowed_range({r.min, r.max, r.min_open}, e->unit), e->allowed) << kHostKeys[i];
    } else if (e->kind == ConfigKind::kInteger) {
      EXPECT_EQ(params::allowed_integers(static_cast<int64_t>(r.min), static_cast<int64_t>(r.max)), e->allowed)
          << kHostKeys[i];
    } else {
      EXPECT_EQ(e->allowed, "one of: board, host");  // 0 board, 1 host
      EXPECT_EQ(r.min, 0.0);
      EXPECT_EQ(r.max, 1.0);
    }
  }
}

TEST(ConfigCheck, TheBenchConfigurationIsAcknowledged) {
  const link::AckPayload ack = check_config(bench(), 42);
  EXPECT_EQ(ack.reason, static_cast<uint8_t>(link::AckReason::kOk));
  EXPECT_EQ(ack.acked_seq, 42U);
  EXPECT_EQ(ack.acked_type, static_cast<uint8_t>(link::FrameType::kConfig));
}

TEST(ConfigCheck, EveryFieldRefusesNaNAndAValuePastItsRangeByIndex) {
  constexpr std::size_t kFloatFields = kConfigFields - 2;  // loop_mode, telemetry_decimation: integers
  for (std::size_t i = 0; i < kConfigFields; ++i) {
    const FieldRange& r = kConfigRanges[i];
    std::vector<double> bad = {r.max * 2.0 + 1.0};
    if (i < kFloatFields) bad.insert(bad.end(), {r.min - std::fabs(r.min) - 1.0, std::nan("")});
    if (i >= kFloatFields && r.min >= 1.0) bad.push_back(r.min - 1.0);  // an integer field's value below it
    for (const double v : bad) {
      link::ConfigPayload c = bench();
      SetField set{i, v};
      link::ConfigPayload::visit(c, set);
      const link::AckPayload ack = check_config(c, 1);
      const auto expected = std::isnan(v) ? link::AckReason::kNonFinite : link::AckReason::kOutOfRange;
      EXPECT_EQ(ack.reason, static_cast<uint8_t>(expected)) << kHostKeys[i] << " = " << v;
      EXPECT_EQ(ack.detail, static_cast<int32_t>(i)) << kHostKeys[i];
    }
  }
  link::ConfigPayload c = bench();
  c.telemetry_decimation = 0;
  EXPECT_EQ(check_config(c, 1).reason, static_cast<uint8_t>(link::AckReason::kOutOfRange));
  c = bench();
  c.loop_mode = 2;
  EXPECT_EQ(check_config(c, 1).detail, 23);
  c = bench();
  c.kp_force = INFINITY;
  EXPECT_EQ(check_config(c, 1).reason, static_cast<uint8_t>(link::AckReason::kNonFinite));
}

TEST(ConfigCheck, UnstableGainsAreRefusedWhereTheHostsDiscreteCheckAgrees) {
  // K_pa below -m_r - K_df c makes a2 negative while a0 stays positive: FF+acc and full are
  // unstable, FF alone (no acceleration term) is not.
  SystemConfig host;
  host.controller.kp_acc_kg = -20.0;
  const link::ConfigPayload c = hw_bridge::config_payload(host);
  const link::AckPayload ack = check_config(c, 7);
  EXPECT_EQ(ack.reason, static_cast<uint8_t>(link::AckReason::kUnstable));
  EXPECT_EQ(ack.detail, kUnstableDetailBase + static_cast<int32_t>(controller::Mode::kFFAcc));
  const uint32_t board = stable_modes(c);
  SystemConfig ideal = host;  // the discrete check on the same plant: no delay, ideal actuator
  ideal.sensors.delay_s = 0.0;
  ideal.actuator.bandwidth_hz = 0.0;
  const controller::Gains<double> gains{host.robot.mass_kg, host.controller.kp_acc_kg, host.controller.ki_acc_n_s_per_m,
                                        host.controller.kp_force, host.controller.kd_force_s};
  EXPECT_EQ(board, controller::stable_modes(ideal, gains));
  EXPECT_NE(board & controller::mode_bit(controller::Mode::kFF), 0U);
  EXPECT_EQ(board & controller::mode_bit(controller::Mode::kFull), 0U);
  // And the bench gains: every mode stable for both.
  const SystemConfig bench_config;
  SystemConfig bench_ideal = bench_config;
  bench_ideal.sensors.delay_s = 0.0;
  bench_ideal.actuator.bandwidth_hz = 0.0;
  const controller::Gains<double> bench_gains{bench_config.robot.mass_kg, bench_config.controller.kp_acc_kg,
                                              bench_config.controller.ki_acc_n_s_per_m,
                                              bench_config.controller.kp_force, bench_config.controller.kd_force_s};
  EXPECT_EQ(stable_modes(bench()), controller::stable_modes(bench_ideal, bench_gains));
}

TEST(ConfigCheck, ARefusedConfigLeavesTheOneInForce) {
  ConfigHolder holder;
  EXPECT_FALSE(holder.valid());
  link::ConfigPayload bad = bench();
  bad.robot_mass_kg = -1.0F;
  EXPECT_EQ(holder.offer(bad, 1).reason, static_cast<uint8_t>(link::AckReason::kOutOfRange));
  EXPECT_FALSE(holder.valid());  // no CONFIG yet: the board must not arm
  const link::ConfigPayload good = bench();
  EXPECT_EQ(holder.offer(good, 2).reason, static_cast<uint8_t>(link::AckReason::kOk));
  ASSERT_TRUE(holder.valid());
  link::ConfigPayload unstable = good;
  unstable.kp_acc_kg = -40.0F;
  EXPECT_EQ(holder.offer(unstable, 3).reason, static_cast<uint8_t>(link::AckReason::kUnstable));
  EXPECT_EQ(holder.config().kp_acc_kg, good.kp_acc_kg);
  EXPECT_TRUE(holder.valid());
}

}  // namespace
}  // namespace lucid::board
