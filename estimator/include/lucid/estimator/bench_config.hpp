// SPDX-License-Identifier: MIT
#pragma once
// The bench estimator's configuration from its physical settings: the exact discretisation at
// the loop period, the initial covariance, the NIS gates by number of rows, the restart and
// lead ticks. Shared by the host (bench_setup.cpp adds the per-row delays) and the interface
// board (from a CONFIG frame), so both filters are the same filter. Portable: no heap, no
// exceptions; call it at configuration time, not per tick.

#include <cmath>
#include <cstdint>

#include "lucid/estimator/bench_estimator.hpp"
#include "lucid/estimator/chi_square.hpp"

namespace lucid::estimator::bench {

template <typename Scalar>
struct Settings {
  Physical<Scalar> physical;
  Noise<Scalar> noise;
  Scalar loop_rate_hz;
  uint32_t use_bits;            ///< sensor_bit::* the filter may use
  Scalar initial_force_std_n;   ///< P0 of f_h
  double nis_gate_probability;  ///< tail probability of the gate (0: no gating)
  Scalar stale_after_s;         ///< a gap longer than this restarts the filter
  Scalar measurement_delay_s;   ///< known delay of every row: the output is predicted ahead
};

/// The configuration with no per-row delays and the default plausibility limits.
template <typename Scalar>
[[nodiscard]] Config<Scalar> make_config(const Settings<Scalar>& s) {
  Config<Scalar> out{};
  out.physical = s.physical;
  out.model = discrete<Scalar>(s.physical, s.noise, Scalar(1) / s.loop_rate_hz);
  out.use_bits = s.use_bits;
  out.initial_position_std_m = Scalar(0.01);
  out.initial_velocity_std_m_per_s = Scalar(0.1);
  out.initial_force_std_n = s.initial_force_std_n;
  for (int dof = 0; dof <= kRowCount; ++dof) {
    out.nis_gate_by_dof[dof] = s.nis_gate_probability > 0.0 && dof > 0
                                   ? static_cast<Scalar>(chi_square_quantile(dof, 1.0 - s.nis_gate_probability))
                                   : Scalar(0);
  }
  out.max_prediction_ticks = static_cast<int>(s.stale_after_s * s.loop_rate_hz) + 1;
  out.output_lead_ticks = static_cast<int>(std::lround(s.measurement_delay_s * s.loop_rate_hz));
  out.limits = Limits<Scalar>{};
  out.reuse_covariance = false;
  out.delayed_c = out.model.c;
  out.history_gain.setZero();
  for (int j = 0; j < kRowCount; ++j) {
    out.row_delay_ticks[j] = 0;
    out.history_gain(j, 0) = out.model.d(j, 0);
  }
  return out;
}

/// `c` in another scalar type: the board computes its configuration in double once (the exact
/// discretisation needs it) and steps the filter in float.
template <typename To, typename From>
[[nodiscard]] Config<To> cast_config(const Config<From>& c) {
  Config<To> out{};
  const auto& p = c.physical;
  out.physical = {static_cast<To>(p.robot_mass_kg), static_cast<To>(p.human_mass_kg),
                  static_cast<To>(p.stiffness_n_per_m), static_cast<To>(p.damping_n_s_per_m),
                  static_cast<To>(p.robot_friction_n_s_per_m)};
  out.model = cast_model<To>(c.model);
  for (int j = 0; j < kRowCount; ++j) out.row_delay_ticks[j] = c.row_delay_ticks[j];
  out.delayed_c = c.delayed_c.template cast<To>();
  out.history_gain = c.history_gain.template cast<To>();
  out.use_bits = c.use_bits;
  out.initial_position_std_m = static_cast<To>(c.initial_position_std_m);
  out.initial_velocity_std_m_per_s = static_cast<To>(c.initial_velocity_std_m_per_s);
  out.initial_force_std_n = static_cast<To>(c.initial_force_std_n);
  for (int i = 0; i <= kRowCount; ++i) out.nis_gate_by_dof[i] = static_cast<To>(c.nis_gate_by_dof[i]);
  out.max_prediction_ticks = c.max_prediction_ticks;
  out.output_lead_ticks = c.output_lead_ticks;
  const auto& l = c.limits;
  out.limits = {static_cast<To>(l.position_m), static_cast<To>(l.velocity_m_per_s),
                static_cast<To>(l.acceleration_m_per_s2), static_cast<To>(l.force_n), static_cast<To>(l.max_variance)};
  out.reuse_covariance = c.reuse_covariance;
  return out;
}

}  // namespace lucid::estimator::bench
