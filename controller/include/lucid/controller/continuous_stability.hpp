// SPDX-License-Identifier: MIT
#pragma once
// The continuous closed loop of the two-mass bench under the law (thesis eq. 2.7b, with the
// corrections of docs/design.md): a2 s^2 + a1 s + a0 with
//   a2 = m_r + K_pa + K_df c,   a1 = K_ia + g c + K K_df,   a0 = g K,
//   g  = 1 + K_pf + (m_r - m_ff) / m_h,
// stable exactly when a2, a1, a0 have one sign (Routh-Hurwitz for a quadratic). Switched-off
// terms count as zero gains. Portable (no heap, no exceptions): the board checks a CONFIG with it
// before it takes it; the host's stricter discrete check (delay, actuator, stability.hpp) uses
// the same coefficients.

#include <cstdint>

#include "lucid/controller/control_law.hpp"
#include "lucid/controller/supervisor.hpp"

namespace lucid::controller {

/// The gains a set of terms uses: the switched-off ones zeroed.
template <typename Scalar>
[[nodiscard]] constexpr Gains<Scalar> active_gains(Gains<Scalar> g, const Terms& terms) {
  if (!terms.feedforward) g.robot_mass_kg = Scalar(0);
  if (!terms.acceleration) g.kp_acc_kg = g.ki_acc_n_s_per_m = Scalar(0);
  if (!terms.force) g.kp_force = g.kd_force_s = Scalar(0);
  return g;
}

/// The terms a mode runs: FF; FF + acc; FF + acc + force; none when not running.
[[nodiscard]] constexpr Terms terms_of(Mode m) {
  return {is_running(m), m == Mode::kFFAcc || m == Mode::kFull, m == Mode::kFull};
}

template <typename Scalar>
struct Quadratic {
  Scalar a2, a1, a0;
  /// Both roots in the open left half plane.
  [[nodiscard]] constexpr bool stable() const {
    return (a2 > Scalar(0) && a1 > Scalar(0) && a0 > Scalar(0)) || (a2 < Scalar(0) && a1 < Scalar(0) && a0 < Scalar(0));
  }
};

/// The closed loop's characteristic polynomial for the plant (m_r, m_h, K, c) and `active`
/// gains (active_gains()).
template <typename Scalar>
[[nodiscard]] constexpr Quadratic<Scalar> closed_loop_polynomial(Scalar robot_mass_kg, Scalar human_mass_kg,
                                                                 Scalar stiffness_n_per_m, Scalar damping_n_s_per_m,
                                                                 const Gains<Scalar>& active) {
  const Scalar gain = Scalar(1) + active.kp_force + (robot_mass_kg - active.robot_mass_kg) / human_mass_kg;
  return {robot_mass_kg + active.kp_acc_kg + active.kd_force_s * damping_n_s_per_m,
          active.ki_acc_n_s_per_m + gain * damping_n_s_per_m + stiffness_n_per_m * active.kd_force_s,
          gain * stiffness_n_per_m};
}

}  // namespace lucid::controller
