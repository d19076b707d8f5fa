// SPDX-License-Identifier: MIT
#pragma once
// The transparency control law of thesis §2.2, as a pure function (no heap, no I/O; templated
// on scalar so it builds for the MCU):
//
//   f_ff       = m_r xdd_h                                          (2.3)
//   f_fb_acc   = K_pa (xdd_h - xdd_r) + K_ia (xd_h - xd_r)           (2.5)
//   f_fb_force = K_pf (f_des - f_i) + K_df (fd_des - fd_i)           (2.6a)
//   f_r        = clamp(f_ff + f_fb_acc + f_fb_force, ±limit), slew-limited
//
// f_i > 0 pushes the human forward (+x); a positive f_r accelerates the robot forward.
// Closed-loop characteristic polynomial (2.7b):
//   (m_r + K_pa) s^2 + (K K_df + K_ia) s + K (1 + K_pf) = 0.

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace lucid::controller {

template <typename Scalar>
struct Gains {
  Scalar robot_mass_kg;     ///< m_r of the feedforward, kg
  Scalar kp_acc_kg;         ///< K_p,a, N/(m/s^2)
  Scalar ki_acc_n_s_per_m;  ///< K_i,a, N/(m/s)
  Scalar kp_force;          ///< K_p,f, N/N
  Scalar kd_force_s;        ///< K_d,f, N/(N/s)
};

/// Which terms are active (thesis: FF, FF + acc, FF + acc + force).
struct Terms {
  bool feedforward = true;
  bool acceleration = true;
  bool force = true;
};

template <typename Scalar>
struct Limits {
  Scalar force_limit_n;      ///< |f_r| <= this, N
  Scalar slew_rate_n_per_s;  ///< |df_r/dt| <= this, N/s; <= 0 disables
};

template <typename Scalar>
struct Inputs {
  Scalar xdd_h, xdd_r;   ///< m/s^2
  Scalar xd_h, xd_r;     ///< m/s
  Scalar f_i, fd_i;      ///< estimated interaction force N and its rate N/s
  Scalar f_des, fd_des;  ///< desired interaction force N and rate N/s (0 for transparency)
};

namespace flag {
constexpr uint32_t kSaturated = 1U;
constexpr uint32_t kSlewLimited = 2U;
constexpr uint32_t kSafeStop = 4U;
}  // namespace flag

template <typename Scalar>
struct Command {
  Scalar f_r, f_ff, f_fb_acc, f_fb_force, f_unlimited;
  uint32_t flags;
};

/// The three unlimited terms of the law for one input (no selection, no limits).
template <typename Scalar>
struct TermValues {
  Scalar f_ff, f_fb_acc, f_fb_force;
};

template <typename Scalar>
[[nodiscard]] bool all_finite(const Inputs<Scalar>& in) {
  return std::isfinite(in.xdd_h) && std::isfinite(in.xdd_r) && std::isfinite(in.xd_h) && std::isfinite(in.xd_r) &&
         std::isfinite(in.f_i) && std::isfinite(in.fd_i) && std::isfinite(in.f_des) && std::isfinite(in.fd_des);
}

template <typename Scalar>
[[nodiscard]] TermValues<Scalar> term_values(const Gains<Scalar>& g, const Inputs<Scalar>& in) {
  return {g.robot_mass_kg * in.xdd_h, g.kp_acc_kg * (in.xdd_h - in.xdd_r) + g.ki_acc_n_s_per_m * (in.xd_h - in.xd_r),
          g.kp_force * (in.f_des - in.f_i) + g.kd_force_s * (in.fd_des - in.fd_i)};
}

/// Sums already weighted terms and applies the slew and force limits. Non-finite terms or
/// `previous_f_r` give zero force with kSafeStop.
template <typename Scalar>
[[nodiscard]] Command<Scalar> limit(const TermValues<Scalar>& t, const Limits<Scalar>& limits, Scalar previous_f_r,
                                    Scalar dt_s) {
  Command<Scalar> c{Scalar(0), t.f_ff, t.f_fb_acc, t.f_fb_force, t.f_ff + t.f_fb_acc + t.f_fb_force, 0U};
  if (!std::isfinite(c.f_unlimited) || !std::isfinite(previous_f_r)) {
    return Command<Scalar>{Scalar(0), Scalar(0), Scalar(0), Scalar(0), Scalar(0), flag::kSafeStop};
  }
  Scalar f = c.f_unlimited;
  if (limits.slew_rate_n_per_s > Scalar(0)) {
    const Scalar step = limits.slew_rate_n_per_s * dt_s;
    const Scalar limited = std::clamp(f, previous_f_r - step, previous_f_r + step);
    if (limited != f) c.flags |= flag::kSlewLimited;
    f = limited;
  }
  const Scalar clipped = std::clamp(f, -limits.force_limit_n, limits.force_limit_n);
  if (clipped != f) c.flags |= flag::kSaturated;
  c.f_r = clipped;
  return c;
}

/// One evaluation. `previous_f_r` and `dt_s` feed the slew limit. Any non-finite input gives
/// zero force with kSafeStop (fail safe).
template <typename Scalar>
[[nodiscard]] Command<Scalar> compute(const Gains<Scalar>& g, const Terms& terms, const Limits<Scalar>& limits,
                                      const Inputs<Scalar>& in, Scalar previous_f_r, Scalar dt_s) {
  if (!all_finite(in)) return Command<Scalar>{Scalar(0), Scalar(0), Scalar(0), Scalar(0), Scalar(0), flag::kSafeStop};
  TermValues<Scalar> t = term_values(g, in);
  if (!terms.feedforward) t.f_ff = Scalar(0);
  if (!terms.acceleration) t.f_fb_acc = Scalar(0);
  if (!terms.force) t.f_fb_force = Scalar(0);
  return limit(t, limits, previous_f_r, dt_s);
}

}  // namespace lucid::controller
