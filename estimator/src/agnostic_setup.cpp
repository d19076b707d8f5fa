// SPDX-License-Identifier: MIT
#include "lucid/estimator/agnostic_setup.hpp"

#include <cmath>
#include <string>

#include "lucid/estimator/agnostic_config.hpp"
#include "lucid/estimator/bench_setup.hpp"

namespace lucid::estimator {

agnostic::Config<double> agnostic_config(const SystemConfig& c, double dt_s) {
  const auto& cal = c.calibration;
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) {
    throw ConfigError("the agnostic estimator's time step is " + std::to_string(dt_s) +
                      " s: a positive finite step is required (a recording with repeated timestamps?)");
  }
  if (cal.regression_enabled && cal.regression_coefficients.size() != agnostic::kRegressionTerms) {
    throw ConfigError("calibration.regression_coefficients: " + std::to_string(cal.regression_coefficients.size()) +
                      " values, " + std::to_string(agnostic::kRegressionTerms) + " required");
  }
  agnostic::Settings<double> s{};
  s.dynamics = {cal.effective_mass_kg, cal.viscous_n_s_per_m, cal.coulomb_n, cal.coulomb_velocity_m_per_s,
                cal.force_offset_n};
  s.noise = {cal.position_std_m, cal.velocity_std_m_per_s, cal.acceleration_std_m_per_s2,
             cal.strap_std_n,    cal.regression_std_n,     cal.acceleration_process_std_m_per_s2,
             cal.force_jerk_std};
  s.strap = {cal.strap_enabled, cal.strap_stiffness_n_per_m, cal.strap_damping_n_s_per_m, cal.strap_offset_n};
  s.regression = {};
  s.regression.enabled = cal.regression_enabled;
  s.regression.replaces_dynamics = cal.regression_replaces_dynamics;
  for (int j = 0; j < agnostic::kRegressionTerms; ++j) {
    const auto i = static_cast<std::size_t>(j);
    s.regression.coefficient[j] = i < cal.regression_coefficients.size() ? cal.regression_coefficients[i] : 0.0;
  }
  s.regression.position_mean_m = cal.regression_position_mean_m;
  s.regression.position_scale_m = cal.regression_position_scale_m;
  s.regression.position_min_m = cal.regression_position_min_m;
  s.regression.position_max_m = cal.regression_position_max_m;
  s.loop_rate_hz = 1.0 / dt_s;
  s.initial_force_std_n = c.estimator.initial_force_std_n;
  s.nis_gate_probability = c.estimator.nis_gate_probability;
  s.output_lead_s = cal.output_lead_s;
  s.session_offset_std_n = cal.session_offset_std_n;
  s.session_offset_dof = cal.session_offset_dof;
  s.tare = {cal.rest_s > 0.0,
            cal.rest_force_n,
            cal.tare_offset_std_n,
            c.estimator.tare_velocity_tolerance_m_per_s,
            c.estimator.tare_acceleration_tolerance_m_per_s2,
            c.estimator.tare_max_correction_n,
            c.estimator.tare_ramp_s,
            cal.tare_offset_dof};
  s.force_variance_scale = cal.force_variance_scale;
  s.offset = {cal.offset_tracking,         cal.interaction_mean_n, cal.interaction_noise_n2_s,
              cal.interaction_noise_n2_s2, cal.offset_max_n,       cal.offset_forget_s};
  return agnostic::make_config<double>(s);
}

}  // namespace lucid::estimator
