// SPDX-License-Identifier: MIT
#pragma once
// What the board checks before it takes a CONFIG (docs/SAFETY.md: "treat every input as
// possibly forged or absurd"): every field finite and inside its range, the loop mode and
// decimation known, and the closed loop stable (continuous_stability.hpp, thesis eq. 2.7b) in
// every running mode with the CONFIG's gains. The answer is an ACK, or a NACK whose reason and
// detail (the field's index in ConfigPayload::visit order, or the unstable mode) say why; the
// caller keeps its old configuration on a NACK. The ranges equal the host's parameter tables
// (tests/hw_bridge/board checks each). Portable: no heap, no exceptions.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "lucid/controller/continuous_stability.hpp"
#include "lucid/controller/supervisor.hpp"
#include "lucid/core/sensor_bits.hpp"
#include "lucid/link/frames.hpp"

namespace lucid::board {

/// An allowed interval: [min, max], or (min, max] when min_open.
struct FieldRange {
  double min;
  double max;
  bool min_open;
  [[nodiscard]] constexpr bool contains(double v) const { return (min_open ? v > min : v >= min) && v <= max; }
};

/// The ranges of ConfigPayload's fields, in its visit() order (the NACK's detail indexes this).
inline constexpr FieldRange kConfigRanges[] = {
    {0.01, 1000, false},  // robot_mass_kg         robot.mass_kg
    {0, 1000, true},      // human_mass_kg         human.mass_kg
    {0, 1e7, true},       // stiffness_n_per_m     coupling.stiffness_n_per_m
    {0, 1e5, false},      // damping_n_s_per_m     coupling.damping_n_s_per_m
    {10, 100000, false},  // loop_rate_hz          loop.rate_hz
    {0, 1e5, true},       // force_limit_n         actuator.force_limit_n
    {1e-4, 1, false},     // fault_ramp_s          controller.fault_ramp_s
    {1e-4, 10, false},    // mode_ramp_s           controller.mode_ramp_s
    {0.001, 1, false},    // heartbeat_timeout_s   board.heartbeat_timeout_s
    {0, 10, true},        // command_timeout_s     actuator.command_timeout_s
    {-1e6, 1e6, false},   // kp_acc_kg             controller.kp_acc_kg
    {0, 1e6, false},      // ki_acc_n_s_per_m      controller.ki_acc_n_s_per_m
    {0, 1e6, false},      // kp_force              controller.kp_force
    {0, 1e6, false},      // kd_force_s            controller.kd_force_s
    {0, 1, true},         // position_std_m        estimator.position_std_m
    {0, 100, true},       // velocity_std_m_per_s  estimator.velocity_std_m_per_s
    {0, 1000, true},      // acceleration_std_m_per_s2
    {0, 1e6, true},       // human_force_rate_std_n_per_s
    {0, 1e6, false},      // acceleration_process_std_m_per_s2
    {0, 1e6, true},       // initial_force_std_n
    {1, 1e6, false},      // max_estimate_n        controller.max_estimate_n
    {0.01, 1e4, false},   // max_speed_m_per_s     controller.max_speed_m_per_s
    {0.1, 1e6, false},    // max_acceleration_m_per_s2
    {0, 1, false},        // loop_mode             board.loop: 0 board, 1 host
    {1, 1000, false},     // telemetry_decimation  board.telemetry_decimation
    {0, 10000, false},    // robot_friction_n_s_per_m  robot.viscous_friction_n_s_per_m
    {0, 10000, true},     // force_std_n           estimator.force_std_n
    {0, 1e9, false},      // slew_rate_n_per_s     controller.slew_rate_n_per_s
    {0, 0.5, false},      // nis_gate_probability  estimator.nis_gate_probability
    {0, 10, true},        // stale_after_s         estimator.stale_after_s
    {0, 0.1, false},      // measurement_delay_s   estimator.measurement_delay_s
    {0, 60, false},       // recover_after_s       controller.recover_after_s
    {0.1, 1000, false},   // status_rate_hz        board.status_rate_hz
    {0, 1e6, false},      // max_seq_gap           controller.max_seq_gap
    {1, 255, false},      // measurement_bits      estimator.measurements (x_r among them: checked below)
    {0, 1, false},        // on_estimate_loss      controller.on_estimate_loss: 0 degrade, 1 stop
    {0, 4, false},        // autostart             controller.autostart + mode: 0 none, 2 FF, 3 FF_ACC, 4 FULL
    {0, 1, false},        // signal_source         controller.signal_source: 0 estimate, 1 sensors
    {0.01, 1e6, false},   // max_estimate_step_n   controller.max_estimate_step_n
    {1, 1e9, false},      // max_estimate_rate_n_per_s
    {0, 1, false},        // estimator_model       estimator.model: 0 bench_random_walk, 1 agnostic (MODEL)
    // model_crc: the CRC-32C of the MODEL the agnostic estimator runs on (any value)
    {0, 4294967295.0, false},
};
inline constexpr std::size_t kConfigFields = sizeof kConfigRanges / sizeof kConfigRanges[0];

/// The ranges of ModelPayload's fields, in its visit() order: the host's [calibration] table's.
inline constexpr FieldRange kModelRanges[] = {
    {0, 1000, true},     // effective_mass_kg
    {-1e5, 1e5, false},  // viscous_n_s_per_m
    {-1e4, 1e4, false},  // coulomb_n
    {0, 10, true},       // coulomb_velocity_m_per_s
    {-1e5, 1e5, false},  // force_offset_n
    {0, 1, true},        // position_std_m
    {0, 100, true},      // velocity_std_m_per_s
    {0, 1e4, true},      // acceleration_std_m_per_s2
    {0, 1e5, true},      // strap_std_n
    {0, 1e5, true},      // regression_std_n
    {0, 1e4, false},     // acceleration_process_std_m_per_s2
    {0, 1e9, true},      // force_jerk_std
    {0, 1, false},       // strap_enabled
    {-1e7, 1e7, false},  // strap_stiffness_n_per_m
    {-1e6, 1e6, false},  // strap_damping_n_s_per_m
    {-1e6, 1e6, false},  // strap_offset_n
    {0, 1, false},       // regression_enabled
    {0, 1, false},       // regression_replaces_dynamics
    {-1e9, 1e9, false},  // regression_coefficient[0] f_r
    {-1e9, 1e9, false},  // [1] xdd_r
    {-1e9, 1e9, false},  // [2] xd_r
    {-1e9, 1e9, false},  // [3] tanh(xd_r / v_c)
    {-1e9, 1e9, false},  // [4] 1
    {-1e9, 1e9, false},  // [5] p
    {-1e9, 1e9, false},  // [6] p^2
    {-1e9, 1e9, false},  // [7] p^3
    {-1e9, 1e9, false},  // [8] xd_h
    {-1e9, 1e9, false},  // [9] xdd_h
    {-1e9, 1e9, false},  // [10] x_r - x_h
    {-1e3, 1e3, false},  // regression_position_mean_m
    {1e-9, 1e3, true},   // regression_position_scale_m
    {-1e3, 1e3, false},  // regression_position_min_m
    {-1e3, 1e3, false},  // regression_position_max_m
    {0, 0.1, false},     // output_lead_s
    {0, 1e4, false},     // session_offset_std_n
    {0, 1, false},       // offset_tracking
    {-1e4, 1e4, false},  // interaction_mean_n
    {1e-6, 1e9, false},  // interaction_noise_n2_s
    {0, 1e3, false},     // offset_max_n
    {1, 600, false},     // offset_forget_s
    {0, 1e6, false},     // session_offset_dof
    {0, 1e9, false},     // interaction_noise_n2_s2
    {1e-3, 1e3, false},  // force_variance_scale
};
inline constexpr std::size_t kModelFields = sizeof kModelRanges / sizeof kModelRanges[0];

/// Indices (visit order) of the fields with a check beyond their range.
inline constexpr int32_t kLoopRateField = 4;
inline constexpr int32_t kMeasurementBitsField = 34;
inline constexpr int32_t kAutostartField = 36;
inline constexpr int32_t kEstimatorModelField = 40;
inline constexpr int32_t kModelCrcField = 41;
inline constexpr int32_t kModelPositionMaxField = 32;  ///< MODEL: min <= max

/// The NACK detail of an unstable CONFIG: 100 + the supervisor's Mode of the first unstable mode.
inline constexpr int32_t kUnstableDetailBase = 100;

namespace detail {
/// Finds the first field that is not finite or not in its range (`ranges`: the payload's table).
template <const FieldRange* Ranges, std::size_t Fields>
struct RangeVisitor {
  std::size_t index = 0;
  link::AckReason reason = link::AckReason::kOk;
  int32_t detail = 0;
  template <class T>
  void operator()(const T& v) {
    if (reason == link::AckReason::kOk) {
      const auto x = static_cast<double>(v);
      if (std::is_floating_point_v<T> && !std::isfinite(x)) {
        reason = link::AckReason::kNonFinite;
        detail = static_cast<int32_t>(index);
      } else if (index >= Fields || !Ranges[index].contains(x)) {
        reason = link::AckReason::kOutOfRange;
        detail = static_cast<int32_t>(index);
      }
    }
    ++index;
  }
};
}  // namespace detail

/// The supervisor's stable_modes for a CONFIG: mode_bit() of each running mode whose closed loop
/// is stable with its gains.
[[nodiscard]] inline uint32_t stable_modes(const link::ConfigPayload& c) {
  const auto d = link::widen;
  const controller::Gains<double> gains{d(c.robot_mass_kg), d(c.kp_acc_kg), d(c.ki_acc_n_s_per_m), d(c.kp_force),
                                        d(c.kd_force_s)};
  uint32_t mask = 0U;
  for (const controller::Mode m : {controller::Mode::kFF, controller::Mode::kFFAcc, controller::Mode::kFull}) {
    const auto q = controller::closed_loop_polynomial<double>(d(c.robot_mass_kg), d(c.human_mass_kg),
                                                              d(c.stiffness_n_per_m), d(c.damping_n_s_per_m),
                                                              controller::active_gains(gains, controller::terms_of(m)));
    if (q.stable()) mask |= controller::mode_bit(m);
  }
  return mask;
}

/// The board's answer to a CONFIG with header seq `seq`.
[[nodiscard]] inline link::AckPayload check_config(const link::ConfigPayload& c, uint32_t seq) {
  link::AckPayload ack{};
  ack.acked_type = static_cast<uint8_t>(link::FrameType::kConfig);
  ack.acked_seq = seq;
  detail::RangeVisitor<kConfigRanges, kConfigFields> ranges;
  link::ConfigPayload::visit(c, ranges);
  if (ranges.reason != link::AckReason::kOk) {
    ack.reason = static_cast<uint8_t>(ranges.reason);
    ack.detail = ranges.detail;
    return ack;
  }
  // Inside their ranges but still meaningless: no robot position for the estimator, or
  // "autostart in ARMED" (autostart runs a mode).
  if ((c.measurement_bits & sensor_bit::kXr) == 0U || (c.measurement_bits & ~sensor_bit::kMeasured) != 0U) {
    ack.reason = static_cast<uint8_t>(link::AckReason::kOutOfRange);
    ack.detail = kMeasurementBitsField;
    return ack;
  }
  if (c.autostart == static_cast<uint8_t>(controller::Mode::kArmed)) {
    ack.reason = static_cast<uint8_t>(link::AckReason::kOutOfRange);
    ack.detail = kAutostartField;
    return ack;
  }
  // The agnostic model does not estimate the human's motion: the law takes the sensors' (as the
  // host's configuration requires).
  if (c.estimator_model == static_cast<uint8_t>(link::EstimatorModel::kAgnostic) && c.signal_source == 0U) {
    ack.reason = static_cast<uint8_t>(link::AckReason::kOutOfRange);
    ack.detail = kEstimatorModelField;
    return ack;
  }
  const uint32_t stable = stable_modes(c);
  for (const controller::Mode m : {controller::Mode::kFF, controller::Mode::kFFAcc, controller::Mode::kFull}) {
    if ((stable & controller::mode_bit(m)) == 0U) {
      ack.reason = static_cast<uint8_t>(link::AckReason::kUnstable);
      ack.detail = kUnstableDetailBase + static_cast<int32_t>(m);
      return ack;
    }
  }
  ack.reason = static_cast<uint8_t>(link::AckReason::kOk);
  return ack;
}

/// The board's answer to a MODEL with header seq `seq` (detail: the field's index in visit order).
[[nodiscard]] inline link::AckPayload check_model(const link::ModelPayload& m, uint32_t seq) {
  link::AckPayload ack{};
  ack.acked_type = static_cast<uint8_t>(link::FrameType::kModel);
  ack.acked_seq = seq;
  detail::RangeVisitor<kModelRanges, kModelFields> ranges;
  link::ModelPayload::visit(m, ranges);
  ack.reason = static_cast<uint8_t>(ranges.reason);
  ack.detail = ranges.detail;
  if (ranges.reason == link::AckReason::kOk && !(m.regression_position_min_m <= m.regression_position_max_m)) {
    ack.reason = static_cast<uint8_t>(link::AckReason::kOutOfRange);
    ack.detail = kModelPositionMaxField;
  }
  return ack;
}

/// The CONFIG the board holds: a new one replaces it only when check_config() acknowledges it.
class ConfigHolder {
 public:
  /// Returns the ACK or NACK to send; on a NACK the configuration in force is unchanged.
  link::AckPayload offer(const link::ConfigPayload& c, uint32_t seq) {
    const link::AckPayload ack = check_config(c, seq);
    if (ack.reason == static_cast<uint8_t>(link::AckReason::kOk)) {
      config_ = c;
      valid_ = true;
    }
    return ack;
  }
  /// False until a CONFIG was acknowledged: the board does not arm without one.
  [[nodiscard]] bool valid() const { return valid_; }
  [[nodiscard]] const link::ConfigPayload& config() const { return config_; }

 private:
  link::ConfigPayload config_{};
  bool valid_ = false;
};

}  // namespace lucid::board
