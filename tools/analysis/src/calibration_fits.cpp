// SPDX-License-Identifier: MIT
#include "lucid/analysis/calibration_fits.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>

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

BlockVariance fit_block_variance(const std::vector<Eigen::VectorXd>& series, const std::vector<double>& dt_s,
                                 double mean, const std::vector<double>& block_s, std::size_t min_blocks) {
  BlockVariance out;
  for (const double t : block_s) {
    BlockVariance::Row row;
    row.block_s = t;
    double sum_sq = 0.0;
    for (std::size_t i = 0; i < series.size() && i < dt_s.size(); ++i) {
      if (!(dt_s[i] > 0.0)) continue;
      const auto len = static_cast<Eigen::Index>(std::lround(t / dt_s[i]));
      if (len < 1) continue;
      for (Eigen::Index first = 0; first + len <= series[i].size(); first += len) {
        const double d = series[i].segment(first, len).mean() - mean;
        if (!std::isfinite(d)) continue;  // a block with a missing value says nothing
        sum_sq += d * d;
        ++row.blocks;
      }
    }
    if (row.blocks < std::max<std::size_t>(min_blocks, 1)) continue;
    row.variance = sum_sq / static_cast<double>(row.blocks);
    if (row.variance > 0.0) out.rows.push_back(row);
  }
  if (out.rows.size() < 2) return out;
  // A batch-means variance from k blocks scatters by about sqrt(2 / k) of its expectation, so
  // the fit is weighted least squares, sum k ((a / T + b / T^2 - V) / model)^2 over a, b >= 0,
  // iterated from model = V (the data) to the fitted model (a Gaussian likelihood's weights).
  // Each pass: the unconstrained solution, or the better one-term fit when it has a negative term.
  const auto n = static_cast<Eigen::Index>(out.rows.size());
  Eigen::Vector2d best = Eigen::Vector2d::Zero();
  Eigen::VectorXd scale(n);
  for (Eigen::Index k = 0; k < n; ++k) scale(k) = out.rows[static_cast<std::size_t>(k)].variance;
  for (int pass = 0; pass < 4; ++pass) {
    Eigen::MatrixXd a(n, 2);
    Eigen::VectorXd y(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      const auto& r = out.rows[static_cast<std::size_t>(k)];
      const double w = std::sqrt(static_cast<double>(r.blocks)) / scale(k);
      a(k, 0) = w / r.block_s;
      a(k, 1) = w / (r.block_s * r.block_s);
      y(k) = w * r.variance;
    }
    best = a.colPivHouseholderQr().solve(y);
    if (!(best(0) >= 0.0 && best(1) >= 0.0)) {
      double best_sse = std::numeric_limits<double>::infinity();
      for (Eigen::Index j = 0; j < 2; ++j) {
        const double c = std::max(a.col(j).dot(y) / a.col(j).squaredNorm(), 0.0);  // one term alone
        const double sse = (a.col(j) * c - y).squaredNorm();
        if (sse < best_sse) {
          best_sse = sse;
          best = Eigen::Vector2d::Zero();
          best(j) = c;
        }
      }
    }
    bool positive = true;
    for (Eigen::Index k = 0; k < n; ++k) {
      const double t = out.rows[static_cast<std::size_t>(k)].block_s;
      const double m = best(0) / t + best(1) / (t * t);
      positive = positive && m > 0.0;
      if (m > 0.0) scale(k) = m;
    }
    if (!positive) break;
  }
  // Beyond the longest block there are no data: the white term carries at least half the
  // model's variance there, so the evidence grows no faster than about a white force's after it
  // (a 1/T^2 term alone would make a long mean look exact).
  const double longest = out.rows.back().block_s;
  const double floor = 0.5 * (best(0) / longest + best(1) / (longest * longest)) * longest;
  out.white_n2_s = std::max(best(0), floor);
  out.bounded_n2_s2 = best(1);
  out.fitted = true;
  return out;
}

}  // namespace lucid::analysis
