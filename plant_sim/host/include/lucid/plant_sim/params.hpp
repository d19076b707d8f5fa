// SPDX-License-Identifier: MIT
#pragma once
// The plant simulator's parameters: the sensors it emulates, the human force it applies, and
// the process itself.
// Each section's table (its _table() in the .cpp) holds every key's default, range, unit and help
// (docs/parameters.md is generated from it). Setup-time only.

#include <cstdint>
#include <string>
#include <vector>

#include "lucid/common/params.hpp"

namespace lucid {

struct SensorParams {
  double imu_rate_hz{};                  ///< IMU output rate, Hz (accelerations)
  double encoder_resolution_m{};         ///< position quantisation step, m
  double velocity_noise_m_per_s{};       ///< velocity noise std, m/s
  double acceleration_noise_m_per_s2{};  ///< IMU noise std, m/s^2
  double force_noise_n{};                ///< load cell noise std, N
  double delay_s{};                      ///< measurement delay of every channel, s
  double position_delay_s{};             ///< extra delay of x_r, x_h, s
  double velocity_delay_s{};             ///< extra delay of xd_r, xd_h, s
  double acceleration_delay_s{};         ///< extra delay of xdd_r, xdd_h (IMUs), s
  double force_delay_s{};                ///< extra delay of f_i (load cell), s
  double robot_position_offset_m{};      ///< encoder zero: added to x_r, m
  double human_position_offset_m{};      ///< encoder zero: added to x_h, m
  double robot_force_offset_n{};         ///< force sensor offset: added to f_r, N
  bool load_cell_fitted{};               ///< the bench has a load cell in the coupling
  bool human_sensors_fitted{};           ///< x_h, xd_h, xdd_h are measured

  SensorParams();  ///< the defaults of sensors_table()
};
[[nodiscard]] const ParamTable<SensorParams>& sensors_table();

struct HumanForceParams {
  double offset_n{};
  std::vector<double> amplitudes_n{};
  std::vector<double> frequencies_hz{};
  std::vector<double> phases_rad{};  // zero-mean momentum: no drift

  HumanForceParams();  ///< the defaults of human_force_table()
};
[[nodiscard]] const ParamTable<HumanForceParams>& human_force_table();

struct PlantSimParams {
  int64_t seed{};               ///< RNG seed of the sensor noise
  int64_t substeps{};           ///< sub-steps per tick (RK4 steps, or f_h's pieces in the exact map)
  std::string integrator{};     ///< "auto" (exact map for a linear plant, else RK4) or "rk4"
  double initial_force_n{};     ///< spring preload at t = 0, N
  double duration_s{};          ///< experiment length, s (0 = until stopped)
  double metrics_start_s{};     ///< force metrics skip the start (controller ramp-in), s
  std::string clock{};          ///< "realtime" or "lockstep"
  double lockstep_timeout_s{};  ///< lockstep: wait this long for a command, s
  double startup_timeout_s{};   ///< wait this long for the first command, s (0 = no wait)

  PlantSimParams();  ///< the defaults of plant_sim_table()
};
[[nodiscard]] const ParamTable<PlantSimParams>& plant_sim_table();

}  // namespace lucid
