// SPDX-License-Identifier: MIT
#include "lucid/hw_bridge/config_payload.hpp"

namespace lucid::hw_bridge {

link::ConfigPayload config_payload(const SystemConfig& c) {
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
  return p;
}

}  // namespace lucid::hw_bridge
