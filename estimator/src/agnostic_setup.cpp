// SPDX-License-Identifier: MIT
#include "lucid/estimator/agnostic_setup.hpp"

#include <cmath>

namespace lucid::estimator {

agnostic::Config<double> agnostic_config(const SystemConfig& c, double dt_s) {
  const auto& cal = c.calibration;
  agnostic::Config<double> cfg{};
  cfg.dynamics = {cal.effective_mass_kg, cal.viscous_n_s_per_m, cal.coulomb_n, cal.coulomb_velocity_m_per_s,
                  cal.force_offset_n};
  const agnostic::Noise<double> noise{cal.position_std_m,
                                      cal.velocity_std_m_per_s,
                                      cal.acceleration_std_m_per_s2,
                                      cal.strap_std_n,
                                      cal.acceleration_process_std_m_per_s2,
                                      cal.force_jerk_std};
  cfg.model = agnostic::discrete<double>(cfg.dynamics, noise, dt_s);
  cfg.strap = {cal.strap_enabled, cal.strap_stiffness_n_per_m, cal.strap_damping_n_s_per_m, cal.strap_offset_n};
  cfg.initial_force_std_n = c.estimator.initial_force_std_n;
  cfg.output_lead_steps = static_cast<int>(std::lround(cal.output_lead_s / dt_s));
  return cfg;
}

}  // namespace lucid::estimator
