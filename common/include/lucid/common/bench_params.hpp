// SPDX-License-Identifier: MIT
#pragma once
// The bench's physical description, shared by every package: the two masses, the strap, the
// actuator and the real-time loop.
// Each section's table (its _table() in the .cpp) holds every key's default, range, unit and help
// (docs/parameters.md is generated from it). Setup-time only.

#include <cstdint>
#include <string>
#include <vector>

#include "lucid/common/params.hpp"

namespace lucid {

struct RobotParams {
  double mass_kg{};                     ///< m_r, kg
  double viscous_friction_n_s_per_m{};  ///< b_r, viscous friction to ground, N·s/m
  double coulomb_friction_n{};          ///< F_c of F_c tanh(xd_r / v_c), plant only, N
  double coulomb_velocity_m_per_s{};    ///< v_c, m/s

  RobotParams();  ///< the defaults of robot_table()
};
[[nodiscard]] const ParamTable<RobotParams>& robot_table();

struct HumanParams {
  double mass_kg{};  ///< m_h, kg

  HumanParams();  ///< the defaults of human_table()
};
[[nodiscard]] const ParamTable<HumanParams>& human_table();

struct CouplingParams {
  double stiffness_n_per_m{};   ///< K, N/m
  double damping_n_s_per_m{};   ///< c, N·s/m
  std::string spring{};         ///< strap shape: linear, cubic, quintic, log (estimator/spring.hpp)
  double spring_reference_m{};  ///< u0 of the nonlinear shapes: g(u0) = K u0, m

  CouplingParams();  ///< the defaults of coupling_table()
};
[[nodiscard]] const ParamTable<CouplingParams>& coupling_table();

struct ActuatorParams {
  double force_limit_n{};      ///< symmetric saturation, N
  double bandwidth_hz{};       ///< 2nd-order actuator natural frequency, Hz; 0 = ideal
  double damping_ratio{};      ///< 2nd-order actuator damping ratio, 1
  double command_timeout_s{};  ///< no command for this long: the drive applies 0 N, s

  ActuatorParams();  ///< the defaults of actuator_table()
};
[[nodiscard]] const ParamTable<ActuatorParams>& actuator_table();

struct LoopParams {
  double rate_hz{};           ///< control tick rate, Hz
  double stream_timeout_s{};  ///< a sample stream silent this long is dead (another may take over), s

  LoopParams();  ///< the defaults of loop_table()
};
[[nodiscard]] const ParamTable<LoopParams>& loop_table();

}  // namespace lucid
