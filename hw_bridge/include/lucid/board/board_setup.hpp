// SPDX-License-Identifier: MIT
#pragma once
// The board's estimator and supervisor from an acknowledged CONFIG (and MODEL): the same settings the host
// derives from its configuration (bench_config.hpp, controller/setup), so the board's loop is
// the host's loop. Computed in double once per CONFIG (off the loop's path), then cast to the
// board's scalar. Portable: no heap, no exceptions.

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "lucid/board/config_check.hpp"
#include "lucid/controller/supervisor.hpp"
#include "lucid/estimator/agnostic_config.hpp"
#include "lucid/estimator/bench_config.hpp"
#include "lucid/link/frames.hpp"

namespace lucid::board {

/// CONFIG's loop_mode.
enum class LoopMode : uint8_t { kBoard = 0, kHost = 1 };

template <typename Scalar>
[[nodiscard]] estimator::bench::Config<Scalar> estimator_config(const link::ConfigPayload& c) {
  namespace bench = estimator::bench;
  const auto d = link::widen;
  const bench::Physical<double> physical{d(c.robot_mass_kg), d(c.human_mass_kg), d(c.stiffness_n_per_m),
                                         d(c.damping_n_s_per_m), d(c.robot_friction_n_s_per_m)};
  const bench::Noise<double> noise{
      d(c.position_std_m), d(c.velocity_std_m_per_s),         d(c.acceleration_std_m_per_s2),
      d(c.force_std_n),    d(c.human_force_rate_std_n_per_s), d(c.acceleration_process_std_m_per_s2)};
  const bench::Settings<double> s{physical,
                                  noise,
                                  d(c.loop_rate_hz),
                                  c.measurement_bits,
                                  d(c.initial_force_std_n),
                                  d(c.nis_gate_probability),
                                  d(c.stale_after_s),
                                  d(c.measurement_delay_s)};
  bench::Config<Scalar> out = bench::cast_config<Scalar>(bench::make_config<double>(s));
  // The board takes its covariance from the schedule once it is periodic (covariance_schedule.hpp).
  out.reuse_covariance = true;
  return out;
}

/// The attachment-agnostic estimator from a CONFIG and the MODEL it names: the host's own
/// agnostic::make_config (agnostic_setup.cpp), in double, cast to the board's scalar. The board
/// takes no tare (no rest reference), but tracks the session offset as the host does.
template <typename Scalar>
[[nodiscard]] estimator::agnostic::Config<Scalar> agnostic_estimator_config(const link::ConfigPayload& c,
                                                                            const link::ModelPayload& m) {
  namespace agn = estimator::agnostic;
  static_assert(link::ModelPayload::kRegressionTerms == static_cast<std::size_t>(agn::kRegressionTerms),
                "MODEL carries every term");
  const auto d = link::widen;
  agn::Settings<double> s{};
  s.dynamics = {d(m.effective_mass_kg), d(m.viscous_n_s_per_m), d(m.coulomb_n), d(m.coulomb_velocity_m_per_s),
                d(m.force_offset_n)};
  s.noise = {d(m.position_std_m), d(m.velocity_std_m_per_s), d(m.acceleration_std_m_per_s2),
             d(m.strap_std_n),    d(m.regression_std_n),     d(m.acceleration_process_std_m_per_s2),
             d(m.force_jerk_std)};
  s.strap = {m.strap_enabled != 0U, d(m.strap_stiffness_n_per_m), d(m.strap_damping_n_s_per_m), d(m.strap_offset_n)};
  s.regression = {};
  s.regression.enabled = m.regression_enabled != 0U;
  s.regression.replaces_dynamics = m.regression_replaces_dynamics != 0U;
  for (int j = 0; j < agn::kRegressionTerms; ++j) s.regression.coefficient[j] = d(m.regression_coefficient[j]);
  s.regression.position_mean_m = d(m.regression_position_mean_m);
  s.regression.position_scale_m = d(m.regression_position_scale_m);
  s.regression.position_min_m = d(m.regression_position_min_m);
  s.regression.position_max_m = d(m.regression_position_max_m);
  s.loop_rate_hz = d(c.loop_rate_hz);
  s.initial_force_std_n = d(c.initial_force_std_n);
  s.nis_gate_probability = d(c.nis_gate_probability);
  s.output_lead_s = d(m.output_lead_s);
  s.session_offset_std_n = d(m.session_offset_std_n);
  s.session_offset_dof = d(m.session_offset_dof);
  s.force_variance_scale = d(m.force_variance_scale);
  s.tare = {false, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};  // no tare on the board
  s.offset = {m.offset_tracking != 0U,      d(m.interaction_mean_n), d(m.interaction_noise_n2_s),
              d(m.interaction_noise_n2_s2), d(m.offset_max_n),       d(m.offset_forget_s)};
  return agn::cast_config<Scalar>(agn::make_config<double>(s));
}

template <typename Scalar>
[[nodiscard]] controller::SupervisorConfig<Scalar> supervisor_config(const link::ConfigPayload& c) {
  namespace ctl = controller;
  const auto to_scalar = [](float v) { return static_cast<Scalar>(v); };
  ctl::SupervisorConfig<Scalar> out{};
  out.gains = {to_scalar(c.robot_mass_kg), to_scalar(c.kp_acc_kg), to_scalar(c.ki_acc_n_s_per_m), to_scalar(c.kp_force),
               to_scalar(c.kd_force_s)};
  out.stable_modes = stable_modes(c);
  out.limits = {to_scalar(c.force_limit_n), to_scalar(c.slew_rate_n_per_s)};
  out.dt_s = static_cast<Scalar>(1.0 / static_cast<double>(c.loop_rate_hz));
  out.mode_ramp_s = to_scalar(c.mode_ramp_s);
  out.fault_ramp_s = to_scalar(c.fault_ramp_s);
  out.max_sample_age_s = Scalar(0);  // the board samples its own sensors: never late on arrival
  out.max_seq_gap = static_cast<int64_t>(c.max_seq_gap);
  out.on_estimate_loss = c.on_estimate_loss == 1 ? ctl::OnEstimateLoss::kStop : ctl::OnEstimateLoss::kDegrade;
  out.estimate_signals = c.signal_source == 0;
  out.autostart = static_cast<ctl::Mode>(c.autostart);
  out.recover_ticks =
      static_cast<int64_t>(std::llround(static_cast<double>(c.recover_after_s) * static_cast<double>(c.loop_rate_hz)));
  return out;
}

/// Whole ticks of `seconds` at the CONFIG's loop rate (the board's own: it refuses another), at least 1.
[[nodiscard]] inline int64_t ticks_of(const link::ConfigPayload& c, float seconds_f) {
  const auto seconds = static_cast<double>(seconds_f);
  const auto n = static_cast<int64_t>(std::llround(seconds * static_cast<double>(c.loop_rate_hz)));
  return n < 1 ? 1 : n;
}

}  // namespace lucid::board
