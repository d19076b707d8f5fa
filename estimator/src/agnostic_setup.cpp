// SPDX-License-Identifier: MIT
#include "lucid/estimator/agnostic_setup.hpp"

#include "lucid/estimator/bench_setup.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace lucid::estimator {

agnostic::Config<double> agnostic_config(const SystemConfig& c, double dt_s) {
  const auto& cal = c.calibration;
  agnostic::Config<double> cfg{};
  cfg.dynamics = {cal.effective_mass_kg, cal.viscous_n_s_per_m, cal.coulomb_n, cal.coulomb_velocity_m_per_s,
                  cal.force_offset_n};
  const agnostic::Noise<double> noise{
      cal.position_std_m, cal.velocity_std_m_per_s, cal.acceleration_std_m_per_s2,
      cal.strap_std_n,    cal.regression_std_n,     cal.acceleration_process_std_m_per_s2,
      cal.force_jerk_std};
  cfg.model = agnostic::discrete<double>(cfg.dynamics, noise, dt_s);
  cfg.strap = {cal.strap_enabled, cal.strap_stiffness_n_per_m, cal.strap_damping_n_s_per_m, cal.strap_offset_n};
  cfg.regression = {};
  cfg.regression.enabled = cal.regression_enabled;
  cfg.regression.replaces_dynamics = cal.regression_replaces_dynamics;
  if (cal.regression_enabled && cal.regression_coefficients.size() != agnostic::kRegressionTerms) {
    throw ConfigError("calibration.regression_coefficients: " + std::to_string(cal.regression_coefficients.size()) +
                      " values, " + std::to_string(agnostic::kRegressionTerms) + " required");
  }
  for (int j = 0; j < agnostic::kRegressionTerms; ++j) {
    const auto i = static_cast<std::size_t>(j);
    cfg.regression.coefficient[j] = i < cal.regression_coefficients.size() ? cal.regression_coefficients[i] : 0.0;
  }
  cfg.regression.position_mean_m = cal.regression_position_mean_m;
  cfg.regression.position_scale_m = cal.regression_position_scale_m;
  cfg.regression.position_min_m = cal.regression_position_min_m;
  cfg.regression.position_max_m = cal.regression_position_max_m;
  cfg.regression.coulomb_velocity_m_per_s = cal.coulomb_velocity_m_per_s;
  cfg.initial_force_std_n = c.estimator.initial_force_std_n;
  for (int dof = 0; dof <= agnostic::kRowCount; ++dof) {
    cfg.nis_gate_by_dof[dof] = c.estimator.nis_gate_probability > 0.0 && dof > 0
                                   ? chi_square_quantile(dof, 1.0 - c.estimator.nis_gate_probability)
                                   : 0.0;
  }
  cfg.output_lead_steps = static_cast<int>(std::lround(cal.output_lead_s / dt_s));
  cfg.session_offset_std_n = cal.session_offset_std_n;
  cfg.tare = {
      cal.rest_s > 0.0,
      cal.rest_force_n,
      cal.tare_offset_std_n,
      c.estimator.tare_velocity_tolerance_m_per_s,
      c.estimator.tare_acceleration_tolerance_m_per_s2,
      c.estimator.tare_max_correction_n,
      dt_s > 0.0 ? std::max<int64_t>(1, static_cast<int64_t>(std::llround(c.estimator.tare_ramp_s / dt_s))) : 1};
  return cfg;
}

}  // namespace lucid::estimator
