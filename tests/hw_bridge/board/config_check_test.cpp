// SPDX-License-Identifier: MIT
// The board's CONFIG check against the host: its ranges are the host's parameter tables', the
// bench configuration passes, every field refuses NaN and a value past its range (naming the
// field), unstable gains are refused by mode where the host's own discrete check (an
// independent eigenvalue computation) also calls them unstable, and a refused CONFIG leaves the
// one in force.
#include "lucid/board/config_check.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "lucid/controller/setup.hpp"
#include "lucid/controller/stability.hpp"
#include "lucid/hw_bridge/config_payload.hpp"

namespace lucid::board {
namespace {

/// Sets field `index` (visit order) of a CONFIG to `value`.
struct SetField {
  std::size_t index = 0;
  double value = 0.0;
  std::size_t at = 0;
  template <class T>
  void operator()(T& v) {
    if (at++ == index) v = static_cast<T>(value);
  }
};

/// Whether field `index` (visit order) is a float.
struct IsFloat {
  std::size_t index = 0;
  bool is_float = false;
  std::size_t at = 0;
  template <class T>
  void operator()(const T&) {
    if (at++ == index) is_float = std::is_floating_point_v<T>;
  }
};

bool field_is_float(std::size_t index) {
  IsFloat v{index};
  const link::ConfigPayload c{};
  link::ConfigPayload::visit(c, v);
  return v.is_float;
}

link::ConfigPayload bench() { return hw_bridge::config_payload(SystemConfig{}); }

std::string key(std::size_t i) { return hw_bridge::config_field_key(static_cast<int32_t>(i)); }

TEST(ConfigCheck, TheBoardsRangesAreTheHostsParameterTables) {
  ASSERT_EQ(static_cast<std::size_t>(hw_bridge::config_field_count()), kConfigFields);
  SystemConfig c;
  const ConfigSchema schema(c);
  for (std::size_t i = 0; i < kConfigFields; ++i) {
    if (static_cast<int32_t>(i) == kModelCrcField) {  // the [calibration] as a whole: any CRC
      EXPECT_EQ(key(i), "calibration");
      EXPECT_EQ(kConfigRanges[i].max, 4294967295.0);
      continue;
    }
    const ConfigEntry* e = schema.find(key(i));
    ASSERT_NE(e, nullptr) << key(i);
    const FieldRange& r = kConfigRanges[i];
    if (e->kind == ConfigKind::kNumber) {
      EXPECT_TRUE(field_is_float(i)) << key(i);
      EXPECT_EQ(params::allowed_range({r.min, r.max, r.min_open}, e->unit), e->allowed) << key(i);
    } else if (e->kind == ConfigKind::kInteger) {
      EXPECT_FALSE(field_is_float(i)) << key(i);
      EXPECT_EQ(params::allowed_integers(static_cast<int64_t>(r.min), static_cast<int64_t>(r.max)), e->allowed)
          << key(i);
    } else if (static_cast<int32_t>(i) == kMeasurementBitsField) {
      EXPECT_EQ(e->allowed, "array of distinct names from: x_r, xd_r, xdd_r, x_h, xd_h, xdd_h, f_i");  // 7 bits
      EXPECT_EQ(r.max, 255.0);
    } else if (static_cast<int32_t>(i) == kEstimatorModelField) {  // the two models a board runs
      EXPECT_NE(e->allowed.find("bench_random_walk"), std::string::npos) << e->allowed;
      EXPECT_NE(e->allowed.find("agnostic"), std::string::npos) << e->allowed;
      EXPECT_EQ(r.max, static_cast<double>(link::EstimatorModel::kAgnostic));
    } else if (static_cast<int32_t>(i) == kAutostartField) {
      EXPECT_EQ(e->allowed, "one of: disabled, ff, ff_acc, full");  // Mode 0, 2, 3, 4
      EXPECT_EQ(r.max, static_cast<double>(controller::Mode::kFull));
    } else {  // a choice: its index
      EXPECT_FALSE(field_is_float(i)) << key(i);
      EXPECT_EQ(r.min, 0.0) << key(i);
      const auto commas = static_cast<double>(std::count(e->allowed.begin(), e->allowed.end(), ','));
      EXPECT_EQ(r.max, commas) << key(i) << ": " << e->allowed;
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
  for (std::size_t i = 0; i < kConfigFields; ++i) {
    const FieldRange& r = kConfigRanges[i];
    std::vector<double> bad;
    if (field_is_float(i)) {
      bad = {r.max * 2.0 + 1.0, r.min - std::fabs(r.min) - 1.0, std::nan("")};
    } else {
      if (r.max < 255.0) bad.push_back(r.max + 1.0);  // u8 fields up to 255 cannot hold more
      if (r.min >= 1.0) bad.push_back(r.min - 1.0);   // an integer field's value below it
    }
    if (static_cast<int32_t>(i) == kMeasurementBitsField) bad = {0.0};
    for (const double v : bad) {
      link::ConfigPayload c = bench();
      SetField set{i, v};
      link::ConfigPayload::visit(c, set);
      const link::AckPayload ack = check_config(c, 1);
      const auto expected = std::isnan(v) ? link::AckReason::kNonFinite : link::AckReason::kOutOfRange;
      EXPECT_EQ(ack.reason, static_cast<uint8_t>(expected)) << key(i) << " = " << v;
      EXPECT_EQ(ack.detail, static_cast<int32_t>(i)) << key(i);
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
  // In range, still refused: no robot position, the actuator force as a measurement, autostart in ARMED.
  for (const uint8_t bits : {uint8_t{sensor_bit::kXdR}, uint8_t{sensor_bit::kXr | sensor_bit::kFr}}) {
    c = bench();
    c.measurement_bits = bits;
    EXPECT_EQ(check_config(c, 1).reason, static_cast<uint8_t>(link::AckReason::kOutOfRange)) << int{bits};
    EXPECT_EQ(check_config(c, 1).detail, kMeasurementBitsField);
  }
  c = bench();
  c.autostart = static_cast<uint8_t>(controller::Mode::kArmed);
  EXPECT_EQ(check_config(c, 1).detail, kAutostartField);
  c.autostart = static_cast<uint8_t>(controller::Mode::kFull);
  EXPECT_EQ(check_config(c, 1).reason, static_cast<uint8_t>(link::AckReason::kOk));
}

TEST(ConfigCheck, TheHostRefusesWhatTheProtocolCannotCarry) {
  SystemConfig c;
  c.estimator.acceleration_delay_s = 0.002;
  try {
    (void)hw_bridge::config_payload(c);
    ADD_FAILURE() << "a per-row delay was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("estimator.acceleration_delay_s"), std::string::npos) << e.what();
  }
  c = SystemConfig{};
  c.estimator.model = "nonlinear";
  EXPECT_THROW((void)hw_bridge::config_payload(c), ConfigError);
  c.board.loop = "host";  // the board's own estimate is then only telemetry
  EXPECT_NO_THROW((void)hw_bridge::config_payload(c));
  c = SystemConfig{};
  c.estimator.model = "agnostic";
  EXPECT_EQ(hw_bridge::config_payload(c).estimator_model, static_cast<uint8_t>(link::EstimatorModel::kAgnostic));
  c.calibration.regression_enabled = true;
  c.calibration.regression_coefficients = {1.0, 2.0};
  try {
    (void)hw_bridge::model_payload(c);
    ADD_FAILURE() << "2 regression coefficients were accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("calibration.regression_coefficients"), std::string::npos) << e.what();
  }
}

/// Sets MODEL field `index` (visit order) to `value`.
link::ModelPayload model_with(std::size_t index, double value) {
  link::ModelPayload m = hw_bridge::model_payload(SystemConfig{});
  SetField set{index, value};
  link::ModelPayload::visit(m, set);
  return m;
}

bool model_field_is_float(std::size_t index) {
  IsFloat v{index};
  const link::ModelPayload m{};
  link::ModelPayload::visit(m, v);
  return v.is_float;
}

// The MODEL's ranges are the host's [calibration] table's, key by key, and every field
// refuses NaN and a value past its range by index.
TEST(ConfigCheck, TheModelsRangesAreTheCalibrationTableAndEveryFieldIsChecked) {
  SystemConfig c;
  const ConfigSchema schema(c);
  for (std::size_t i = 0; i < kModelFields; ++i) {
    std::string k = hw_bridge::model_field_key(static_cast<int32_t>(i));
    ASSERT_FALSE(k.empty()) << i;
    const auto bracket = k.find('[');
    if (bracket != std::string::npos) k = k.substr(0, bracket);  // one array, one range
    const ConfigEntry* e = schema.find(k);
    ASSERT_NE(e, nullptr) << k;
    const FieldRange& r = kModelRanges[i];
    if (e->kind == ConfigKind::kNumber) {
      EXPECT_TRUE(model_field_is_float(i)) << k;
      EXPECT_EQ(params::allowed_range({r.min, r.max, r.min_open}, e->unit), e->allowed) << k;
    } else if (e->kind == ConfigKind::kNumberArray) {
      EXPECT_TRUE(model_field_is_float(i)) << k;
      EXPECT_EQ(params::allowed_numbers({r.min, r.max, r.min_open}, e->unit), e->allowed) << k;
    } else {  // a flag
      EXPECT_FALSE(model_field_is_float(i)) << k;
      EXPECT_EQ(r.min, 0.0) << k;
      EXPECT_EQ(r.max, 1.0) << k;
    }
  }
  EXPECT_STREQ(hw_bridge::model_field_key(static_cast<int32_t>(kModelFields)), "");
  EXPECT_EQ(check_model(hw_bridge::model_payload(c), 9).reason, static_cast<uint8_t>(link::AckReason::kOk));
  for (std::size_t i = 0; i < kModelFields; ++i) {
    const FieldRange& r = kModelRanges[i];
    const std::vector<double> bad =
        model_field_is_float(i) ? std::vector<double>{r.max * 2.0 + 1.0, r.min - std::fabs(r.min) - 1.0, std::nan("")}
                                : std::vector<double>{r.max + 1.0};
    for (const double v : bad) {
      const link::AckPayload ack = check_model(model_with(i, v), 1);
      const auto expected = std::isnan(v) ? link::AckReason::kNonFinite : link::AckReason::kOutOfRange;
      EXPECT_EQ(ack.reason, static_cast<uint8_t>(expected)) << i << " = " << v;
      EXPECT_EQ(ack.detail, static_cast<int32_t>(i)) << i;
      EXPECT_EQ(ack.acked_type, static_cast<uint8_t>(link::FrameType::kModel));
    }
  }
  link::ModelPayload m = hw_bridge::model_payload(c);
  m.regression_position_min_m = 0.5F;
  m.regression_position_max_m = 0.1F;  // each in range, the interval empty
  EXPECT_EQ(check_model(m, 1).reason, static_cast<uint8_t>(link::AckReason::kOutOfRange));
  EXPECT_EQ(check_model(m, 1).detail, kModelPositionMaxField);
  // The agnostic model estimates no human motion: a CONFIG that feeds the law from the estimate is refused.
  link::ConfigPayload config = bench();
  config.estimator_model = static_cast<uint8_t>(link::EstimatorModel::kAgnostic);
  config.signal_source = 0;
  EXPECT_EQ(check_config(config, 1).reason, static_cast<uint8_t>(link::AckReason::kOutOfRange));
  EXPECT_EQ(check_config(config, 1).detail, kEstimatorModelField);
  config.signal_source = 1;
  EXPECT_EQ(check_config(config, 1).reason, static_cast<uint8_t>(link::AckReason::kOk));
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
