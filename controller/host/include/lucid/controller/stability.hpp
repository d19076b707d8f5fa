// SPDX-License-Identifier: MIT
#pragma once
// Stability and tuning of the transparency controller (host side: dynamic Eigen, no MCU).
//
// Continuous, ideal (thesis eq. 2.7b, extended by the strap damping c and a feedforward mass
// m_ff that may differ from the plant's m_r). With e = x_r - x_h, f_i = K e + c e', f_h = 0:
//   a2 e'' + a1 e' + a0 e = 0,   a2 = m_r + K_pa + K_df c
//                                a1 = K_ia + g c + K K_df,   a0 = g K,   g = 1 + K_pf + (m_r - m_ff) / m_h
// Routh-Hurwitz for a quadratic: stable iff a2, a1, a0 are all positive (or all negative).
// The thesis's conditions 2.23 rest on eq. 2.10b, which puts K_df into the stiffness term; they
// are not used.
//
// Discrete: the loop as it runs, sampled at dt with the command held (ZOH), the law reading
// the sample of d ticks ago, and an optional second-order actuator. The state is
//   [e, e', (f_a, f_a')], the previous command u[k-1], and the law's output of the last d ticks.
// The robot acceleration a sample carries depends on the force applied just before it,
// i.e. u[k-1] (ideal actuator): a large K_pa turns this into a one-tick loop with a pole at
// -K_pa/m_r, which the continuous test cannot see. Saturation, friction and the estimator's
// own dynamics are not in the model (the estimate is taken as the true signal).

#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "lucid/config/config.hpp"
#include "lucid/controller/control_law.hpp"

namespace lucid::controller {

struct LoopModel {
  double robot_mass_kg = 16.0;                       ///< plant m_r
  double human_mass_kg = 8.9;                        ///< m_h
  double stiffness_n_per_m = 1e4;                    ///< K
  double damping_n_s_per_m = 175.0;                  ///< c
  Gains<double> gains{16.0, 0.0, 300.0, 1.0, 0.08};  ///< gains.robot_mass_kg is m_ff
  Terms terms{};
  double dt_s = 2e-4;
  int delay_ticks = 0;               ///< the law reads the sample of this many ticks ago
  double actuator_bandwidth_hz = 0;  ///< 0 = ideal
  double actuator_damping_ratio = 0.7;
};

/// The loop of a lucid configuration (delay rounded to whole ticks).
[[nodiscard]] LoopModel loop_model(const SystemConfig& c);

struct ContinuousVerdict {
  bool stable = false;
  double a2 = 0, a1 = 0, a0 = 0;
  std::complex<double> roots[2];
  double natural_hz = 0;     ///< sqrt(a0 / a2) / 2 pi
  double damping_ratio = 0;  ///< a1 / (2 sqrt(a2 a0))
  std::string reason;        ///< why not stable (the failing coefficient), empty if stable
};

[[nodiscard]] ContinuousVerdict continuous_verdict(const LoopModel& m);

/// The discrete closed loop as matrices: x[k+1] = (A + alpha B C) x[k] is the loop with its
/// loop gain scaled by alpha (alpha = 1: as configured); C x is the command u[k].
struct DiscreteLoop {
  Eigen::MatrixXd a, b, c;
};

[[nodiscard]] DiscreteLoop discrete_loop(const LoopModel& m);

struct DiscreteVerdict {
  bool stable = false;
  double spectral_radius = 0;
  double gain_margin = 0;       ///< loop-gain factor (> 1) at which it turns unstable; inf if none up to 1e3
  double phase_margin_deg = 0;  ///< at the loop's unit-gain crossing(s); 180 if it never crosses
  double crossover_hz = 0;      ///< the crossing that sets the phase margin (0 if none)
  int delay_margin_ticks = 0;   ///< extra ticks of delay it tolerates (-1 if unstable; searched up to 256)
  std::string reason;           ///< why not stable, empty if stable
};

[[nodiscard]] DiscreteVerdict discrete_verdict(const LoopModel& m);

/// Only the verdict (spectral radius < 1), without the margins: cheap.
[[nodiscard]] bool discrete_stable(const LoopModel& m);

/// Critically damped gains from thesis eq. 2.8 (corrected): each feedback alone gives a double
/// root at the same place. Force only: m_r s^2 + K K_df s + K (1 + K_pf) -> K_df = 2 sqrt(m_r
/// (1 + K_pf) / K); acceleration only: (m_r + K_pa) s^2 + K_ia s + K -> K_ia^2 = 4 K (m_r + K_pa)
/// (2.8b); same root (2.8c): K K_df / (2 m_r) = K_ia / (2 (m_r + K_pa)). One gain is free.
struct TuneResult {
  Gains<double> gains{};
  double root_rad_per_s = 0;  ///< the common double root -sqrt(K (1 + K_pf) / m_r)
  std::string error;          ///< non-empty: the free value admits no solution (why)
};

/// `free_gain` is one of kp_force, kd_force_s, kp_acc_kg, ki_acc_n_s_per_m.
[[nodiscard]] TuneResult tune_critically_damped(double robot_mass_kg, double stiffness_n_per_m,
                                                const std::string& free_gain, double value);

}  // namespace lucid::controller
