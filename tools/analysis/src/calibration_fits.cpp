// SPDX-License-Identifier: MIT
#include "lucid/analysis/calibration_fits.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>

#include "lucid/estimator/portable_math.hpp"

namespace lucid::analysis {

LinearFit least_squares(const Eigen::MatrixXd& a, const Eigen::VectorXd& y) {
  LinearFit f;
  f.coef = a.colPivHouseholderQr().solve(y);
  const Eigen::VectorXd r = y - a * f.coef;
  f.samples = static_cast<std::size_t>(y.size());
  f.residual_rms = y.size() > 0 ? std::sqrt(r.squaredNorm() / static_cast<double>(y.size())) : 0.0;
  const double mean = y.size() > 0 ? y.mean() : 0.0;
  const double total = (y.array() - mean).square().sum();
  f.r_squared = total > 0 ? 1.0 - r.squaredNorm() / total : 0.0;
  return f;
}

RobotDynamicsFit fit_robot_dynamics(const Eigen::VectorXd& xdd_r, const Eigen::VectorXd& xd_r,
                                    const Eigen::VectorXd& f_r, const Eigen::VectorXd& f_i,
                                    double coulomb_velocity_m_per_s) {
  const Eigen::Index n = xdd_r.size();
  Eigen::MatrixXd a(n, 4);
  Eigen::VectorXd y(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    a.row(k) << xdd_r(k), xd_r(k), estimator::portable_tanh(xd_r(k) / coulomb_velocity_m_per_s), 1.0;
    y(k) = f_r(k) - f_i(k);
  }
  RobotDynamicsFit r;
  r.fit = least_squares(a, y);
  r.mass_kg = r.fit.coef(0);
  r.viscous_n_s_per_m = r.fit.coef(1);
  r.coulomb_n = r.fit.coef(2);
  r.offset_n = r.fit.coef(3);
  return r;
}

StrapFit fit_strap(const Eigen::VectorXd& deflection_m, const Eigen::VectorXd& deflection_rate_m_per_s,
                   const Eigen::VectorXd& f_i) {
  const Eigen::Index n = deflection_m.size();
  Eigen::MatrixXd a(n, 3);
  for (Eigen::Index k = 0; k < n; ++k) a.row(k) << deflection_m(k), deflection_rate_m_per_s(k), 1.0;
  StrapFit s;
  s.fit = least_squares(a, f_i);
  s.stiffness_n_per_m = s.fit.coef(0);
  s.damping_n_s_per_m = s.fit.coef(1);
  s.offset_n = s.fit.coef(2);
  return s;
}

double integral_time_scale_s(const Eigen::VectorXd& x, double dt_s, double max_lag_s) {
  const Eigen::Index n = x.size();
  if (n < 2 || !(dt_s > 0.0)) return 0.0;
  const Eigen::VectorXd d = x.array() - x.mean();
  const double c0 = d.squaredNorm();
  if (!(c0 > 0.0)) return 0.0;
  const auto max_lag = std::min<Eigen::Index>(n - 1, static_cast<Eigen::Index>(max_lag_s / dt_s));
  double sum = 0.5;  // lag 0, by the trapezoid rule: white noise gets dt / 2, var of a mean var / n
  for (Eigen::Index lag = 1; lag <= max_lag; ++lag) {
    const double rho = d.head(n - lag).dot(d.tail(n - lag)) / c0;
    if (!(rho > 0.0)) break;
    sum += rho;
  }
  return sum * dt_s;
}

}  // namespace lucid::analysis
