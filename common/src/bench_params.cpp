// SPDX-License-Identifier: MIT
#include "lucid/common/bench_params.hpp"

#include <cmath>
#include <limits>

namespace lucid {

const ParamTable<RobotParams>& robot_table() {
  static const ParamTable<RobotParams> table(
      "robot", "Robot-side cart (thesis §2.1, m_r)",
      {number("mass_kg", &RobotParams::mass_kg, 16.0, {0.01, 1000}, "kg", "robot mass m_r"),
       number("viscous_friction_n_s_per_m", &RobotParams::viscous_friction_n_s_per_m, 0.0, {0, 1e4}, "N*s/m",
              "viscous friction of the robot cart to ground"),
       number("coulomb_friction_n", &RobotParams::coulomb_friction_n, 0.0, {0, 1e4}, "N",
              "plant-sim: Coulomb friction F_c tanh(xd_r / v_c) of the robot cart (0 = none)"),
       number("coulomb_velocity_m_per_s", &RobotParams::coulomb_velocity_m_per_s, 1e-4, {1e-7, 1}, "m/s",
              "plant-sim: v_c of the Coulomb friction")});
  return table;
}

RobotParams::RobotParams() { robot_table().set_defaults(*this); }

const ParamTable<HumanParams>& human_table() {
  static const ParamTable<HumanParams> table(
      "human", "Human-side mass (thesis §2.1, m_h)",
      {number("mass_kg", &HumanParams::mass_kg, 8.9, {0, 1000, true}, "kg", "human mass m_h")});
  return table;
}

HumanParams::HumanParams() { human_table().set_defaults(*this); }

const ParamTable<CouplingParams>& coupling_table() {
  static const ParamTable<CouplingParams> table(
      "coupling", "The strap between them: f_i = K (x_r - x_h) + c (xd_r - xd_h)",
      {number("stiffness_n_per_m", &CouplingParams::stiffness_n_per_m, 10000.0, {0, 1e7, true}, "N/m",
              "strap stiffness K"),
       number("damping_n_s_per_m", &CouplingParams::damping_n_s_per_m, 175.0, {0, 1e5}, "N*s/m", "strap damping c"),
       choice("spring", &CouplingParams::spring, "linear", {"linear", "cubic", "quintic", "log"},
              "strap shape g(u): K u, K u0 (u/u0)^3, K u0 (u/u0)^5, K u0 sign(u) ln(1 + |u|/u0)"),
       number("spring_reference_m", &CouplingParams::spring_reference_m, 0.003, {1e-6, 1}, "m",
              "u0 of the nonlinear strap shapes (where they give K u0)")});
  return table;
}

CouplingParams::CouplingParams() { coupling_table().set_defaults(*this); }

const ParamTable<ActuatorParams>& actuator_table() {
  static const ParamTable<ActuatorParams> table(
      "actuator", "Linear motor driving the robot cart",
      {number("force_limit_n", &ActuatorParams::force_limit_n, 250.0, {0, 1e5, true}, "N",
              "actuator force saturation (symmetric)"),
       number("bandwidth_hz", &ActuatorParams::bandwidth_hz, 0.0, {0, 1e4}, "Hz",
              "2nd-order actuator natural frequency (0 = ideal actuator)"),
       number("damping_ratio", &ActuatorParams::damping_ratio, 0.7, {0, 10, true}, "",
              "2nd-order actuator damping ratio"),
       number("command_timeout_s", &ActuatorParams::command_timeout_s, 0.002, {0, 10, true}, "s",
              "no command for this long: the drive applies zero force")});
  return table;
}

ActuatorParams::ActuatorParams() { actuator_table().set_defaults(*this); }

const ParamTable<LoopParams>& loop_table() {
  static const ParamTable<LoopParams> table(
      "loop", "The real-time loop of the interface board",
      {number("rate_hz", &LoopParams::rate_hz, 5000.0, {10, 100000}, "Hz", "control tick rate"),
       number("stream_timeout_s", &LoopParams::stream_timeout_s, 0.5, {0.001, 60}, "s",
              "a sample stream silent this long is dead: another stream (a restarted producer) may take over; "
              "before that, a second stream is a conflict")});
  return table;
}

LoopParams::LoopParams() { loop_table().set_defaults(*this); }

}  // namespace lucid
