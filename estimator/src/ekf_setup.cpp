// SPDX-License-Identifier: MIT
#include "lucid/estimator/ekf_setup.hpp"

#include "lucid/common/spring_names.hpp"
#include "lucid/estimator/bench_setup.hpp"

namespace lucid::estimator {

bool is_ekf_model(const std::string& model) {
  return model == "bench_human_model" || model == "adaptive" || model == "nonlinear";
}

ekf::Config<double> ekf_config(const SystemConfig& c) {
  const auto& e = c.estimator;
  if (!is_ekf_model(e.model)) {
    throw ConfigError("estimator.model = \"" + e.model +
                      "\" is not an EKF model (bench_human_model, adaptive, nonlinear)");
  }
  const bench::Config<double> lin = bench_config(c);  // shared: rows, gates, limits, initial stds
  ekf::Config<double> out{};
  const bool nonlinear = e.model == "nonlinear";
  const bool adapt = e.model != "bench_human_model";
  out.spring = {nonlinear ? spring_shape(e.spring_model) : SpringShape::kLinear, c.coupling.stiffness_n_per_m,
                c.coupling.spring_reference_m};
  out.robot_mass_kg = c.robot.mass_kg;
  out.human_mass_kg = c.human.mass_kg;
  out.damping_n_s_per_m = c.coupling.damping_n_s_per_m;
  out.robot_friction_n_s_per_m = c.robot.viscous_friction_n_s_per_m;
  out.dt_s = 1.0 / c.loop.rate_hz;
  out.acceleration_process_std = e.acceleration_process_std_m_per_s2;
  out.human_force_rate_std = e.human_force_rate_std_n_per_s;
  out.scale_rate_std = adapt ? e.stiffness_scale_rate_std : 0.0;
  out.damping_rate_std = adapt ? e.damping_rate_std_n_s_per_m : 0.0;
  out.offset_rate_std = adapt ? e.offset_rate_std_n : 0.0;
  const double stds[bench::kRowCount] = {e.position_std_m, e.velocity_std_m_per_s, e.acceleration_std_m_per_s2,
                                         e.position_std_m, e.velocity_std_m_per_s, e.acceleration_std_m_per_s2,
                                         e.force_std_n};
  for (int j = 0; j < bench::kRowCount; ++j) out.row_std[j] = stds[j];
  auto& hm = out.human_model;
  hm.enabled = e.model == "bench_human_model" || e.human_model;
  hm.terms = static_cast<int>(e.human_model_amplitudes_n.size());
  if (hm.terms > ekf::kMaxHumanModelTerms) {
    throw ConfigError("estimator.human_model_amplitudes_n: " + std::to_string(hm.terms) + " terms, at most " +
                      std::to_string(ekf::kMaxHumanModelTerms) + " allowed");
  }
  hm.offset_n = e.human_model_offset_n;
  for (int k = 0; k < hm.terms; ++k) {
    const auto i = static_cast<std::size_t>(k);
    hm.amplitude_n[k] = e.human_model_amplitudes_n[i];
    hm.frequency_hz[k] = e.human_model_frequencies_hz[i];
    hm.phase_rad[k] = e.human_model_phases_rad[i];
  }
  hm.std_n = e.human_model_std_n;
  out.use_bits = lin.use_bits;
  out.initial_position_std_m = lin.initial_position_std_m;
  out.initial_velocity_std_m_per_s = lin.initial_velocity_std_m_per_s;
  out.initial_force_std_n = lin.initial_force_std_n;
  out.initial_scale_std = adapt ? e.initial_scale_std : 0.0;
  out.initial_damping_std = adapt ? e.initial_damping_std_n_s_per_m : 0.0;
  out.initial_offset_std = adapt ? e.initial_offset_std_n : 0.0;
  for (int dof = 0; dof <= ekf::kRowCount; ++dof) {
    out.nis_gate_by_dof[dof] =
        e.nis_gate_probability > 0.0 && dof > 0 ? chi_square_quantile(dof, 1.0 - e.nis_gate_probability) : 0.0;
  }
  out.max_prediction_ticks = lin.max_prediction_ticks;
  out.limits = lin.limits;
  return out;
}

}  // namespace lucid::estimator
