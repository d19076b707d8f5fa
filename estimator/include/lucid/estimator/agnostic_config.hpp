// SPDX-License-Identifier: MIT
#pragma once
// The attachment-agnostic estimator's configuration from its settings (the calibration and the
// filter's own), shared by the host (agnostic_setup.cpp, from SystemConfig) and the board
// (board_setup.hpp, from CONFIG + MODEL), so both run the same filter. Portable: no heap, no
// exceptions.

#include <cmath>
#include <cstdint>

#include "lucid/estimator/agnostic_model.hpp"
#include "lucid/estimator/chi_square.hpp"

namespace lucid::estimator::agnostic {

/// What a tare needs (TareConfig, with its ramp in seconds).
template <typename Scalar>
struct TareSettings {
  bool reference_known;
  Scalar rest_force_n;
  Scalar offset_std_n;
  Scalar velocity_tolerance_m_per_s;
  Scalar acceleration_tolerance_m_per_s2;
  Scalar max_correction_n;
  Scalar ramp_s;
  Scalar offset_dof;  ///< sessions offset_std_n was measured over (0: a Gaussian prior)
};

/// What offset tracking needs (OffsetTracking, with its forgetting as a time constant).
template <typename Scalar>
struct OffsetSettings {
  bool enabled;
  Scalar mean_n;
  Scalar noise_n2_s;
  Scalar noise_n2_s2;
  Scalar max_n;
  Scalar forget_s;  ///< > 0
};

template <typename Scalar>
struct Settings {
  Dynamics<Scalar> dynamics;
  Noise<Scalar> noise;
  Strap<Scalar> strap;
  Regression<Scalar> regression;  ///< its coulomb_velocity_m_per_s is the dynamics' (set here)
  Scalar loop_rate_hz;
  Scalar initial_force_std_n;
  double nis_gate_probability;  ///< tail probability of the gate (0: no gating)
  Scalar output_lead_s;
  Scalar session_offset_std_n;
  Scalar session_offset_dof;  ///< sessions session_offset_std_n was measured over (0: a Gaussian prior)
  Scalar force_variance_scale;
  TareSettings<Scalar> tare;
  OffsetSettings<Scalar> offset;
};

/// Discretised for a filter stepping at s.loop_rate_hz (exact ZOH + Van Loan).
template <typename Scalar>
[[nodiscard]] Config<Scalar> make_config(const Settings<Scalar>& s) {
  const Scalar dt_s = Scalar(1) / s.loop_rate_hz;
  Config<Scalar> cfg{};
  cfg.dynamics = s.dynamics;
  cfg.model = discrete<Scalar>(s.dynamics, s.noise, dt_s);
  cfg.strap = s.strap;
  cfg.regression = s.regression;
  cfg.regression.coulomb_velocity_m_per_s = s.dynamics.coulomb_velocity_m_per_s;
  cfg.initial_force_std_n = s.initial_force_std_n;
  for (int dof = 0; dof <= kRowCount; ++dof) {
    cfg.nis_gate_by_dof[dof] = s.nis_gate_probability > 0.0 && dof > 0
                                   ? static_cast<Scalar>(chi_square_quantile(dof, 1.0 - s.nis_gate_probability))
                                   : Scalar(0);
  }
  cfg.output_lead_steps = static_cast<int>(std::lround(s.output_lead_s * s.loop_rate_hz));
  cfg.session_offset_std_n = s.session_offset_std_n;
  cfg.session_offset_dof = s.session_offset_dof;
  cfg.force_variance_scale = s.force_variance_scale;
  const auto ramp = static_cast<int64_t>(std::llround(s.tare.ramp_s * s.loop_rate_hz));
  cfg.tare = {s.tare.reference_known,
              s.tare.rest_force_n,
              s.tare.offset_std_n,
              s.tare.velocity_tolerance_m_per_s,
              s.tare.acceleration_tolerance_m_per_s2,
              s.tare.max_correction_n,
              ramp < 1 ? int64_t{1} : ramp,
              s.tare.offset_dof};
  cfg.offset = {s.offset.enabled,
                s.offset.mean_n,
                s.offset.noise_n2_s,
                s.offset.noise_n2_s2,
                s.offset.max_n,
                static_cast<Scalar>(-std::expm1(-static_cast<double>(dt_s) / static_cast<double>(s.offset.forget_s))),
                dt_s};
  return cfg;
}

/// `c` in another scalar type: the board computes its configuration in double once (the exact
/// discretisation needs it) and steps the filter in float.
template <typename To, typename From>
[[nodiscard]] Config<To> cast_config(const Config<From>& c) {
  const auto to = [](From v) { return static_cast<To>(v); };
  Config<To> out{};
  const auto& d = c.dynamics;
  out.dynamics = {to(d.mass_kg), to(d.viscous_n_s_per_m), to(d.coulomb_n), to(d.coulomb_velocity_m_per_s),
                  to(d.force_offset_n)};
  out.model = cast_model<To>(c.model);
  out.strap = {c.strap.enabled, to(c.strap.stiffness_n_per_m), to(c.strap.damping_n_s_per_m), to(c.strap.offset_n)};
  const auto& r = c.regression;
  out.regression.enabled = r.enabled;
  out.regression.replaces_dynamics = r.replaces_dynamics;
  for (int j = 0; j < kRegressionTerms; ++j) out.regression.coefficient[j] = to(r.coefficient[j]);
  out.regression.position_mean_m = to(r.position_mean_m);
  out.regression.position_scale_m = to(r.position_scale_m);
  out.regression.position_min_m = to(r.position_min_m);
  out.regression.position_max_m = to(r.position_max_m);
  out.regression.coulomb_velocity_m_per_s = to(r.coulomb_velocity_m_per_s);
  out.initial_force_std_n = to(c.initial_force_std_n);
  for (int i = 0; i <= kRowCount; ++i) out.nis_gate_by_dof[i] = to(c.nis_gate_by_dof[i]);
  out.output_lead_steps = c.output_lead_steps;
  out.session_offset_std_n = to(c.session_offset_std_n);
  out.session_offset_dof = to(c.session_offset_dof);
  out.force_variance_scale = to(c.force_variance_scale);
  const auto& t = c.tare;
  out.tare = {t.reference_known,
              to(t.rest_force_n),
              to(t.offset_std_n),
              to(t.velocity_tolerance_m_per_s),
              to(t.acceleration_tolerance_m_per_s2),
              to(t.max_correction_n),
              t.ramp_samples,
              to(t.offset_dof)};
  out.offset = {c.offset.enabled,   to(c.offset.mean_n), to(c.offset.noise_n2_s), to(c.offset.noise_n2_s2),
                to(c.offset.max_n), to(c.offset.loss),   to(c.offset.dt_s)};
  return out;
}

}  // namespace lucid::estimator::agnostic
