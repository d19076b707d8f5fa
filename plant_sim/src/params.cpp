// SPDX-License-Identifier: MIT
#include "lucid/plant_sim/params.hpp"

#include <cmath>
#include <limits>

namespace lucid {

const ParamTable<SensorParams>& sensors_table() {
  static const ParamTable<SensorParams> table(
      "sensors", "Sensors of the bench (what the plant simulator emulates)",
      {number("imu_rate_hz", &SensorParams::imu_rate_hz, 400.0, {0, 100000, true}, "Hz", "IMU sample rate"),
       number("encoder_resolution_m", &SensorParams::encoder_resolution_m, 1e-6, {0, 0.01}, "m",
              "encoder quantisation step (0 = none)"),
       number("velocity_noise_m_per_s", &SensorParams::velocity_noise_m_per_s, 1e-3, {0, 10}, "m/s",
              "velocity noise std"),
       number("acceleration_noise_m_per_s2", &SensorParams::acceleration_noise_m_per_s2, 0.05, {0, 100}, "m/s^2",
              "IMU acceleration noise std"),
       number("force_noise_n", &SensorParams::force_noise_n, 0.5, {0, 1000}, "N", "load cell noise std"),
       number("delay_s", &SensorParams::delay_s, 0.0, {0, 1}, "s", "measurement delay of every channel"),
       number("position_delay_s", &SensorParams::position_delay_s, 0.0, {0, 0.0128}, "s",
              "extra delay of x_r and x_h (on top of delay_s)"),
       number("velocity_delay_s", &SensorParams::velocity_delay_s, 0.0, {0, 0.0128}, "s",
              "extra delay of xd_r and xd_h"),
       number("acceleration_delay_s", &SensorParams::acceleration_delay_s, 0.0, {0, 0.0128}, "s",
              "extra delay of xdd_r and xdd_h (the IMUs)"),
       number("force_delay_s", &SensorParams::force_delay_s, 0.0, {0, 0.0128}, "s",
              "extra delay of f_i (the load cell)"),
       number("robot_position_offset_m", &SensorParams::robot_position_offset_m, 0.0, {-10, 10}, "m",
              "the robot encoder's zero (another session's homing): added to x_r"),
       number("human_position_offset_m", &SensorParams::human_position_offset_m, 0.0, {-10, 10}, "m",
              "the human-side encoder's zero: added to x_h"),
       number("robot_force_offset_n", &SensorParams::robot_force_offset_n, 0.0, {-1e4, 1e4}, "N",
              "the robot force sensor's offset (drift between sessions): added to f_r"),
       flag("load_cell_fitted", &SensorParams::load_cell_fitted, true, "a load cell measures f_i"),
       flag("human_sensors_fitted", &SensorParams::human_sensors_fitted, true,
            "human-side encoder and IMU are fitted")});
  return table;
}

SensorParams::SensorParams() { sensors_table().set_defaults(*this); }

const ParamTable<HumanForceParams>& human_force_table() {
  static const ParamTable<HumanForceParams> table(
      "human_force", "Human force profile f_h(t) = offset + sum_k a_k sin(2 pi f_k t + phi_k)",
      {number("offset_n", &HumanForceParams::offset_n, 0.0, {-1e4, 1e4}, "N", "constant human force"),
       numbers("amplitudes_n", &HumanForceParams::amplitudes_n, std::vector<double>{30.0, 12.0, 5.0}, {-1e4, 1e4}, "N",
               "amplitudes of the human force sines"),
       numbers("frequencies_hz", &HumanForceParams::frequencies_hz, std::vector<double>{0.5, 1.3, 2.9}, {0, 1000}, "Hz",
               "frequencies of the human force sines"),
       numbers("phases_rad", &HumanForceParams::phases_rad, std::vector<double>{M_PI_2, -M_PI_2, M_PI_2}, {-100, 100},
               "rad", "phases of the human force sines (the defaults give zero-mean momentum: no drift)")},
      [](const HumanForceParams& hf) {
        if (hf.amplitudes_n.size() != hf.frequencies_hz.size() || hf.amplitudes_n.size() != hf.phases_rad.size()) {
          throw ConfigError("human_force: amplitudes_n, frequencies_hz and phases_rad must have the same length (got " +
                            std::to_string(hf.amplitudes_n.size()) + ", " + std::to_string(hf.frequencies_hz.size()) +
                            ", " + std::to_string(hf.phases_rad.size()) + ")");
        }
      });
  return table;
}

HumanForceParams::HumanForceParams() { human_force_table().set_defaults(*this); }

const ParamTable<PlantSimParams>& plant_sim_table() {
  static const ParamTable<PlantSimParams> table(
      "plant_sim", "Plant simulator process",
      {integer("seed", &PlantSimParams::seed, 1, 0, std::numeric_limits<int64_t>::max(),
               "seed of the sensor-noise RNG"),
       integer("substeps", &PlantSimParams::substeps, 4, 1, 1000,
               "sub-steps per tick: RK4 steps, or the pieces f_h is interpolated in by the exact map"),
       choice("integrator", &PlantSimParams::integrator, "auto", {"auto", "rk4"},
              "auto: a linear plant (linear strap, no Coulomb friction) by its exact map, else RK4; rk4: RK4 always"),
       number("initial_force_n", &PlantSimParams::initial_force_n, 0.0, {-1e4, 1e4}, "N", "spring preload at t = 0"),
       number("duration_s", &PlantSimParams::duration_s, 10.0, {0, 1e7}, "s", "experiment length (0 = until stopped)"),
       number("metrics_start_s", &PlantSimParams::metrics_start_s, 0.5, {0, 1e7}, "s",
              "the force and estimate metrics start here (skipping the controller's ramp-in)"),
       choice("clock", &PlantSimParams::clock, "realtime", {"realtime", "lockstep"},
              "realtime: ticks at loop.rate_hz on the wall clock; lockstep: tick k+1 after command k"),
       number("lockstep_timeout_s", &PlantSimParams::lockstep_timeout_s, 0.5, {0, 60, true}, "s",
              "lockstep: wait this long for a command before counting a timeout"),
       number("startup_timeout_s", &PlantSimParams::startup_timeout_s, 20.0, {0, 600}, "s",
              "wait this long for the first command before starting (0 = do not wait)")});
  return table;
}

PlantSimParams::PlantSimParams() { plant_sim_table().set_defaults(*this); }

}  // namespace lucid
