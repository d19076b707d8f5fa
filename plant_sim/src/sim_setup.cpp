// SPDX-License-Identifier: MIT
#include "lucid/plant_sim/sim_setup.hpp"

#include "lucid/common/spring_names.hpp"

namespace lucid::plant_sim {

SimulationParams simulation_params(const SystemConfig& c) {
  SimulationParams p;
  p.plant.robot_mass_kg = c.robot.mass_kg;
  p.plant.human_mass_kg = c.human.mass_kg;
  p.plant.stiffness_n_per_m = c.coupling.stiffness_n_per_m;
  p.plant.spring_shape = estimator::spring_shape(c.coupling.spring);
  p.plant.spring_reference_m = c.coupling.spring_reference_m;
  p.plant.damping_n_s_per_m = c.coupling.damping_n_s_per_m;
  p.plant.robot_friction_n_s_per_m = c.robot.viscous_friction_n_s_per_m;
  p.plant.robot_coulomb_n = c.robot.coulomb_friction_n;
  p.plant.robot_coulomb_velocity_m_per_s = c.robot.coulomb_velocity_m_per_s;
  p.plant.force_limit_n = c.actuator.force_limit_n;
  p.plant.actuator_bandwidth_hz = c.actuator.bandwidth_hz;
  p.plant.actuator_damping_ratio = c.actuator.damping_ratio;
  p.sensors.loop_rate_hz = c.loop.rate_hz;
  p.sensors.imu_rate_hz = c.sensors.imu_rate_hz;
  p.sensors.encoder_resolution_m = c.sensors.encoder_resolution_m;
  p.sensors.velocity_noise_m_per_s = c.sensors.velocity_noise_m_per_s;
  p.sensors.acceleration_noise_m_per_s2 = c.sensors.acceleration_noise_m_per_s2;
  p.sensors.force_noise_n = c.sensors.force_noise_n;
  p.sensors.delay_s = c.sensors.delay_s;
  p.sensors.position_delay_s = c.sensors.position_delay_s;
  p.sensors.velocity_delay_s = c.sensors.velocity_delay_s;
  p.sensors.acceleration_delay_s = c.sensors.acceleration_delay_s;
  p.sensors.force_delay_s = c.sensors.force_delay_s;
  p.sensors.robot_position_offset_m = c.sensors.robot_position_offset_m;
  p.sensors.human_position_offset_m = c.sensors.human_position_offset_m;
  p.sensors.robot_force_offset_n = c.sensors.robot_force_offset_n;
  p.sensors.load_cell_fitted = c.sensors.load_cell_fitted;
  p.sensors.human_sensors_fitted = c.sensors.human_sensors_fitted;
  p.sensors.seed = static_cast<uint64_t>(c.plant_sim.seed);
  const auto& hf = c.human_force;
  p.human_force = SumOfSines(hf.offset_n, hf.amplitudes_n.data(), hf.frequencies_hz.data(), hf.phases_rad.data(),
                             hf.amplitudes_n.size());
  p.loop_rate_hz = c.loop.rate_hz;
  p.substeps = static_cast<int>(c.plant_sim.substeps);
  p.initial_force_n = c.plant_sim.initial_force_n;
  p.exact_when_linear = c.plant_sim.integrator == "auto";
  return p;
}

}  // namespace lucid::plant_sim
