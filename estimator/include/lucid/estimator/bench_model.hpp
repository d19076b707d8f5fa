// SPDX-License-Identifier: MIT
#pragma once
// The two-mass bench model of thesis §2.1/§2.2.5, corrected: it is written in continuous
// time and discretised exactly (discretize.hpp) instead of the thesis's eq. 2.29/2.30, and the
// acceleration rows carry their input feed-through.
//
//   state x = [x_r, xd_r, x_h, xd_h, f_h]   (m, m/s, m, m/s, N), input u = [f_r] (N)
//   f_i      = K (x_r - x_h) + c (xd_r - xd_h)
//   m_r xdd_r = f_r - f_i - b_r xd_r
//   m_h xdd_h = f_h + f_i
//   d f_h/dt  = w_h              (random walk: no human model, thesis Fig. 3.4)
//   z = [x_r, xd_r, xdd_r, x_h, xd_h, xdd_h, f_i] = C x + D u,  D = e_{xdd_r} / m_r

#include <Eigen/Core>

#include "lucid/estimator/discretize.hpp"
#include "lucid/estimator/kalman_filter.hpp"

namespace lucid::estimator::bench {

/// Named state indices (never magic numbers).
enum State : int { kXr = 0, kXdR, kXh, kXdH, kFh, kStateSize };
/// Named measurement rows; their order is the order of sensor_sample_t's fields (f_r excluded).
enum Row : int { kRowXr = 0, kRowXdR, kRowXddR, kRowXh, kRowXdH, kRowXddH, kRowFi, kRowCount };
constexpr int kInputSize = 1;

template <typename Scalar>
struct Physical {
  Scalar robot_mass_kg;
  Scalar human_mass_kg;
  Scalar stiffness_n_per_m;
  Scalar damping_n_s_per_m;
  Scalar robot_friction_n_s_per_m;
};

template <typename Scalar>
struct Noise {
  Scalar position_std_m;
  Scalar velocity_std_m_per_s;
  Scalar acceleration_std_m_per_s2;
  Scalar force_std_n;
  Scalar human_force_rate_std_n_per_s;       ///< random-walk intensity of f_h, N/sqrt(s)
  Scalar acceleration_process_std_m_per_s2;  ///< unmodelled acceleration, (m/s^2)/sqrt(Hz)
};

template <typename Scalar>
using Model = LinearModel<Scalar, kStateSize, kInputSize, kRowCount>;

template <typename Scalar>
struct Continuous {
  Eigen::Matrix<Scalar, kStateSize, kStateSize> a;
  Eigen::Matrix<Scalar, kStateSize, kInputSize> b;
  Eigen::Matrix<Scalar, kStateSize, kStateSize> q;  ///< spectral density of the process noise
  Eigen::Matrix<Scalar, kRowCount, kStateSize> c;
  Eigen::Matrix<Scalar, kRowCount, kInputSize> d;
  Eigen::Matrix<Scalar, kRowCount, kRowCount> r;
};

/// Row vector h with f_i = h x.
template <typename Scalar>
[[nodiscard]] Eigen::Matrix<Scalar, 1, kStateSize> interaction_row(const Physical<Scalar>& p) {
  Eigen::Matrix<Scalar, 1, kStateSize> h = Eigen::Matrix<Scalar, 1, kStateSize>::Zero();
  h(kXr) = p.stiffness_n_per_m;
  h(kXh) = -p.stiffness_n_per_m;
  h(kXdR) = p.damping_n_s_per_m;
  h(kXdH) = -p.damping_n_s_per_m;
  return h;
}

template <typename Scalar>
[[nodiscard]] Continuous<Scalar> continuous(const Physical<Scalar>& p, const Noise<Scalar>& n) {
  Continuous<Scalar> m;
  const Eigen::Matrix<Scalar, 1, kStateSize> fi = interaction_row(p);
  Eigen::Matrix<Scalar, 1, kStateSize> xdd_r = -fi / p.robot_mass_kg;
  xdd_r(kXdR) -= p.robot_friction_n_s_per_m / p.robot_mass_kg;
  Eigen::Matrix<Scalar, 1, kStateSize> xdd_h = fi / p.human_mass_kg;
  xdd_h(kFh) += Scalar(1) / p.human_mass_kg;

  m.a.setZero();
  m.a(kXr, kXdR) = Scalar(1);
  m.a.row(kXdR) = xdd_r;
  m.a(kXh, kXdH) = Scalar(1);
  m.a.row(kXdH) = xdd_h;
  m.b.setZero();
  m.b(kXdR, 0) = Scalar(1) / p.robot_mass_kg;

  m.q.setZero();
  const Scalar qa = n.acceleration_process_std_m_per_s2 * n.acceleration_process_std_m_per_s2;
  m.q(kXdR, kXdR) = qa;
  m.q(kXdH, kXdH) = qa;
  m.q(kFh, kFh) = n.human_force_rate_std_n_per_s * n.human_force_rate_std_n_per_s;

  m.c.setZero();
  m.c(kRowXr, kXr) = Scalar(1);
  m.c(kRowXdR, kXdR) = Scalar(1);
  m.c.row(kRowXddR) = xdd_r;
  m.c(kRowXh, kXh) = Scalar(1);
  m.c(kRowXdH, kXdH) = Scalar(1);
  m.c.row(kRowXddH) = xdd_h;
  m.c.row(kRowFi) = fi;
  m.d.setZero();
  m.d(kRowXddR, 0) = Scalar(1) / p.robot_mass_kg;  // xdd_r = (f_r - f_i - b_r xd_r) / m_r

  m.r.setZero();
  const auto sq = [](Scalar v) { return v * v; };
  m.r(kRowXr, kRowXr) = sq(n.position_std_m);
  m.r(kRowXh, kRowXh) = sq(n.position_std_m);
  m.r(kRowXdR, kRowXdR) = sq(n.velocity_std_m_per_s);
  m.r(kRowXdH, kRowXdH) = sq(n.velocity_std_m_per_s);
  m.r(kRowXddR, kRowXddR) = sq(n.acceleration_std_m_per_s2);
  m.r(kRowXddH, kRowXddH) = sq(n.acceleration_std_m_per_s2);
  m.r(kRowFi, kRowFi) = sq(n.force_std_n);
  return m;
}

/// The discrete model for a filter stepping every dt_s seconds.
template <typename Scalar>
[[nodiscard]] Model<Scalar> discrete(const Physical<Scalar>& p, const Noise<Scalar>& n, Scalar dt_s) {
  const Continuous<Scalar> cm = continuous(p, n);
  const auto sys = discretize<Scalar, kStateSize, kInputSize>(cm.a, cm.b, cm.q, dt_s);
  Model<Scalar> m;
  m.a = sys.a;
  m.b = sys.b;
  m.q = sys.q;
  m.c = cm.c;
  m.d = cm.d;
  m.r = cm.r;
  m.rows = index_rows(m.r);
  return m;
}

}  // namespace lucid::estimator::bench
