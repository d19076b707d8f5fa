// SPDX-License-Identifier: MIT
#include "lucid/hw_bridge/config_payload.hpp"

#include <string>

#include "lucid/controller/setup.hpp"
#include "lucid/estimator/bench_setup.hpp"

namespace lucid::hw_bridge {

namespace {

constexpr const char* kFieldKeys[] = {"robot.mass_kg",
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
                                      "board.telemetry_decimation",
                                      "robot.viscous_friction_n_s_per_m",
                                      "estimator.force_std_n",
                                      "controller.slew_rate_n_per_s",
                                      "estimator.nis_gate_probability",
                                      "estimator.stale_after_s",
                                      "estimator.measurement_delay_s",
                                      "controller.recover_after_s",
                                      "board.status_rate_hz",
                                      "controller.max_seq_gap",
                                      "estimator.measurements",
                                      "controller.on_estimate_loss",
                                      "controller.mode",
                                      "controller.signal_source",
                                      "controller.max_estimate_step_n",
                                      "controller.max_estimate_rate_n_per_s",
                                      "estimator.model",
                                      "calibration"};
constexpr int32_t kFieldCount = sizeof kFieldKeys / sizeof kFieldKeys[0];

constexpr const char* kModelKeys[] = {"calibration.effective_mass_kg",
                                      "calibration.viscous_n_s_per_m",
                                      "calibration.coulomb_n",
                                      "calibration.coulomb_velocity_m_per_s",
                                      "calibration.force_offset_n",
                                      "calibration.position_std_m",
                                      "calibration.velocity_std_m_per_s",
                                      "calibration.acceleration_std_m_per_s2",
                                      "calibration.strap_std_n",
                                      "calibration.regression_std_n",
                                      "calibration.acceleration_process_std_m_per_s2",
                                      "calibration.force_jerk_std",
                                      "calibration.strap_enabled",
                                      "calibration.strap_stiffness_n_per_m",
                                      "calibration.strap_damping_n_s_per_m",
                                      "calibration.strap_offset_n",
                                      "calibration.regression_enabled",
                                      "calibration.regression_replaces_dynamics",
                                      "calibration.regression_coefficients[0]",
                                      "calibration.regression_coefficients[1]",
                                      "calibration.regression_coefficients[2]",
                                      "calibration.regression_coefficients[3]",
                                      "calibration.regression_coefficients[4]",
                                      "calibration.regression_coefficients[5]",
                                      "calibration.regression_coefficients[6]",
                                      "calibration.regression_coefficients[7]",
                                      "calibration.regression_coefficients[8]",
                                      "calibration.regression_coefficients[9]",
                                      "calibration.regression_coefficients[10]",
                                      "calibration.regression_position_mean_m",
                                      "calibration.regression_position_scale_m",
                                      "calibration.regression_position_min_m",
                                      "calibration.regression_position_max_m",
                                      "calibration.output_lead_s",
                                      "calibration.session_offset_std_n",
                                      "calibration.offset_tracking",
                                      "calibration.interaction_mean_n",
                                      "calibration.interaction_noise_n2_s",
                                      "calibration.offset_max_n",
                                      "calibration.offset_forget_s",
                                      "calibration.session_offset_dof",
                                      "calibration.interaction_noise_n2_s2",
                                      "calibration.force_variance_scale"};
constexpr int32_t kModelFieldCount = sizeof kModelKeys / sizeof kModelKeys[0];

/// What the link protocol cannot carry: refused with the key, its value and what is allowed.
void check_representable(const SystemConfig& c) {
  const auto refuse = [](const std::string& key, const std::string& value, const std::string& allowed) {
    throw ConfigError(key + " = " + value + ": the interface board (link protocol " +
                      std::to_string(link::kProtocolVersion) + ") takes " + allowed);
  };
  if (c.board.loop == "board" && c.estimator.model != "bench_random_walk" && c.estimator.model != "agnostic") {
    refuse("estimator.model", "\"" + c.estimator.model + "\"",
           "\"bench_random_walk\" or \"agnostic\" in board-loop mode (or set board.loop = \"host\")");
  }
  const auto& e = c.estimator;
  const std::pair<const char*, double> delays[] = {{"estimator.position_delay_s", e.position_delay_s},
                                                   {"estimator.velocity_delay_s", e.velocity_delay_s},
                                                   {"estimator.acceleration_delay_s", e.acceleration_delay_s},
                                                   {"estimator.force_delay_s", e.force_delay_s}};
  for (const auto& [key, value] : delays) {
    if (value != 0.0) refuse(key, std::to_string(value), "0 only (no per-row delay compensation on the board)");
  }
  if (c.board.telemetry_decimation > 65535) {
    refuse("board.telemetry_decimation", std::to_string(c.board.telemetry_decimation), "at most 65535");
  }
}

}  // namespace

const char* model_field_key(int32_t index) { return index >= 0 && index < kModelFieldCount ? kModelKeys[index] : ""; }

link::ModelPayload model_payload(const SystemConfig& c) {
  const auto& cal = c.calibration;
  if (cal.regression_enabled && cal.regression_coefficients.size() != link::ModelPayload::kRegressionTerms) {
    throw ConfigError("calibration.regression_coefficients: " + std::to_string(cal.regression_coefficients.size()) +
                      " values, " + std::to_string(link::ModelPayload::kRegressionTerms) + " required");
  }
  const auto f = [](double v) { return static_cast<float>(v); };
  link::ModelPayload m;
  m.effective_mass_kg = f(cal.effective_mass_kg);
  m.viscous_n_s_per_m = f(cal.viscous_n_s_per_m);
  m.coulomb_n = f(cal.coulomb_n);
  m.coulomb_velocity_m_per_s = f(cal.coulomb_velocity_m_per_s);
  m.force_offset_n = f(cal.force_offset_n);
  m.position_std_m = f(cal.position_std_m);
  m.velocity_std_m_per_s = f(cal.velocity_std_m_per_s);
  m.acceleration_std_m_per_s2 = f(cal.acceleration_std_m_per_s2);
  m.strap_std_n = f(cal.strap_std_n);
  m.regression_std_n = f(cal.regression_std_n);
  m.acceleration_process_std_m_per_s2 = f(cal.acceleration_process_std_m_per_s2);
  m.force_jerk_std = f(cal.force_jerk_std);
  m.strap_enabled = cal.strap_enabled ? 1 : 0;
  m.strap_stiffness_n_per_m = f(cal.strap_stiffness_n_per_m);
  m.strap_damping_n_s_per_m = f(cal.strap_damping_n_s_per_m);
  m.strap_offset_n = f(cal.strap_offset_n);
  m.regression_enabled = cal.regression_enabled ? 1 : 0;
  m.regression_replaces_dynamics = cal.regression_replaces_dynamics ? 1 : 0;
  for (std::size_t j = 0; j < link::ModelPayload::kRegressionTerms; ++j) {
    m.regression_coefficient[j] = j < cal.regression_coefficients.size() ? f(cal.regression_coefficients[j]) : 0.0F;
  }
  m.regression_position_mean_m = f(cal.regression_position_mean_m);
  m.regression_position_scale_m = f(cal.regression_position_scale_m);
  m.regression_position_min_m = f(cal.regression_position_min_m);
  m.regression_position_max_m = f(cal.regression_position_max_m);
  m.output_lead_s = f(cal.output_lead_s);
  m.session_offset_std_n = f(cal.session_offset_std_n);
  m.offset_tracking = cal.offset_tracking ? 1 : 0;
  m.interaction_mean_n = f(cal.interaction_mean_n);
  m.interaction_noise_n2_s = f(cal.interaction_noise_n2_s);
  m.offset_max_n = f(cal.offset_max_n);
  m.offset_forget_s = f(cal.offset_forget_s);
  m.session_offset_dof = f(cal.session_offset_dof);
  m.interaction_noise_n2_s2 = f(cal.interaction_noise_n2_s2);
  m.force_variance_scale = f(cal.force_variance_scale);
  return m;
}

const char* config_field_key(int32_t index) { return index >= 0 && index < kFieldCount ? kFieldKeys[index] : ""; }

int32_t config_field_count() { return kFieldCount; }

link::ConfigPayload config_payload(const SystemConfig& c) {
  check_representable(c);
  const auto f = [](double v) { return static_cast<float>(v); };
  link::ConfigPayload p;
  p.robot_mass_kg = f(c.robot.mass_kg);
  p.human_mass_kg = f(c.human.mass_kg);
  p.stiffness_n_per_m = f(c.coupling.stiffness_n_per_m);
  p.damping_n_s_per_m = f(c.coupling.damping_n_s_per_m);
  p.loop_rate_hz = f(c.loop.rate_hz);
  p.force_limit_n = f(c.actuator.force_limit_n);
  p.fault_ramp_s = f(c.controller.fault_ramp_s);
  p.mode_ramp_s = f(c.controller.mode_ramp_s);
  p.heartbeat_timeout_s = f(c.board.heartbeat_timeout_s);
  p.command_timeout_s = f(c.actuator.command_timeout_s);
  p.kp_acc_kg = f(c.controller.kp_acc_kg);
  p.ki_acc_n_s_per_m = f(c.controller.ki_acc_n_s_per_m);
  p.kp_force = f(c.controller.kp_force);
  p.kd_force_s = f(c.controller.kd_force_s);
  p.position_std_m = f(c.estimator.position_std_m);
  p.velocity_std_m_per_s = f(c.estimator.velocity_std_m_per_s);
  p.acceleration_std_m_per_s2 = f(c.estimator.acceleration_std_m_per_s2);
  p.human_force_rate_std_n_per_s = f(c.estimator.human_force_rate_std_n_per_s);
  p.acceleration_process_std_m_per_s2 = f(c.estimator.acceleration_process_std_m_per_s2);
  p.initial_force_std_n = f(c.estimator.initial_force_std_n);
  p.max_estimate_n = f(c.controller.max_estimate_n);
  p.max_speed_m_per_s = f(c.controller.max_speed_m_per_s);
  p.max_acceleration_m_per_s2 = f(c.controller.max_acceleration_m_per_s2);
  p.loop_mode = c.board.loop == "host" ? 1 : 0;
  p.telemetry_decimation = static_cast<uint16_t>(c.board.telemetry_decimation);
  p.robot_friction_n_s_per_m = f(c.robot.viscous_friction_n_s_per_m);
  p.force_std_n = f(c.estimator.force_std_n);
  p.slew_rate_n_per_s = f(c.controller.slew_rate_n_per_s);
  p.nis_gate_probability = f(c.estimator.nis_gate_probability);
  p.stale_after_s = f(c.estimator.stale_after_s);
  p.measurement_delay_s = f(c.estimator.measurement_delay_s);
  p.recover_after_s = f(c.controller.recover_after_s);
  p.status_rate_hz = f(c.board.status_rate_hz);
  p.max_seq_gap = static_cast<uint32_t>(c.controller.max_seq_gap);
  p.measurement_bits = static_cast<uint8_t>(estimator::measurement_bits(c.estimator.measurements));
  p.on_estimate_loss = c.controller.on_estimate_loss == "stop" ? 1 : 0;
  p.autostart = c.controller.autostart ? static_cast<uint8_t>(controller::mode_from_name(c.controller.mode)) : 0;
  p.signal_source = c.controller.signal_source == "sensor" ? 1 : 0;
  p.max_estimate_step_n = f(c.controller.max_estimate_step_n);
  p.max_estimate_rate_n_per_s = f(c.controller.max_estimate_rate_n_per_s);
  p.estimator_model = static_cast<uint8_t>(c.estimator.model == "agnostic" ? link::EstimatorModel::kAgnostic
                                                                           : link::EstimatorModel::kBench);
  p.model_crc = p.estimator_model == static_cast<uint8_t>(link::EstimatorModel::kAgnostic)
                    ? link::payload_crc(model_payload(c))
                    : 0U;
  return p;
}

}  // namespace lucid::hw_bridge
