// SPDX-License-Identifier: MIT
#include "lucid/estimator/bench_setup.hpp"

#include <algorithm>
#include <cmath>
#include <map>

namespace lucid::estimator {

double chi_square_quantile(int dof, double probability) {
  // CDF of chi-square(k) = P(k/2, x/2), the regularised lower incomplete gamma function, by its
  // series P(a, y) = e^{-y} y^a sum_n y^n / Gamma(a + n + 1); the quantile by bisection.
  const double a = 0.5 * dof;
  const auto cdf = [a](double x) {
    const double y = 0.5 * x;
    if (y <= 0.0) return 0.0;
    double term = std::exp(-y + a * std::log(y) - std::lgamma(a + 1.0));
    double sum = term;
    for (int n = 1; n < 2000 && term > 1e-17 * sum; ++n) {
      term *= y / (a + n);
      sum += term;
    }
    return std::min(sum, 1.0);
  };
  double lo = 0.0, hi = 1000.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (cdf(mid) < probability ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

uint32_t measurement_bits(const std::vector<std::string>& names) {
  static const std::map<std::string, uint32_t> bits = {
      {"x_r", sensor_bit::kXr},   {"xd_r", sensor_bit::kXdR},   {"xdd_r", sensor_bit::kXddR}, {"x_h", sensor_bit::kXh},
      {"xd_h", sensor_bit::kXdH}, {"xdd_h", sensor_bit::kXddH}, {"f_i", sensor_bit::kFi}};
  uint32_t out = 0;
  for (const auto& n : names) {
    const auto it = bits.find(n);
    if (it == bits.end()) throw ConfigError("estimator.measurements: unknown measurement '" + n + "'");
    out |= it->second;
  }
  return out;
}

bench::Physical<double> bench_physical(const SystemConfig& c) {
  return {c.robot.mass_kg, c.human.mass_kg, c.coupling.stiffness_n_per_m, c.coupling.damping_n_s_per_m,
          c.robot.viscous_friction_n_s_per_m};
}

bench::Noise<double> bench_noise(const SystemConfig& c) {
  const auto& e = c.estimator;
  return {e.position_std_m, e.velocity_std_m_per_s,         e.acceleration_std_m_per_s2,
          e.force_std_n,    e.human_force_rate_std_n_per_s, e.acceleration_process_std_m_per_s2};
}

bench::Config<double> bench_config(const SystemConfig& c) {
  bench::Config<double> out{};
  out.physical = bench_physical(c);
  out.model = bench::discrete<double>(out.physical, bench_noise(c), 1.0 / c.loop.rate_hz);
  out.use_bits = measurement_bits(c.estimator.measurements);
  if ((out.use_bits & sensor_bit::kXr) == 0U) {
    throw ConfigError("estimator.measurements must include \"x_r\" (the bench model needs the robot position)");
  }
  out.initial_position_std_m = 0.01;
  out.initial_velocity_std_m_per_s = 0.1;
  out.initial_force_std_n = c.estimator.initial_force_std_n;
  for (int dof = 0; dof <= bench::kRowCount; ++dof) {
    out.nis_gate_by_dof[dof] = c.estimator.nis_gate_probability > 0.0 && dof > 0
                                   ? chi_square_quantile(dof, 1.0 - c.estimator.nis_gate_probability)
                                   : 0.0;
  }
  out.max_prediction_ticks = static_cast<int>(c.estimator.stale_after_s * c.loop.rate_hz) + 1;
  out.output_lead_ticks = static_cast<int>(std::lround(c.estimator.measurement_delay_s * c.loop.rate_hz));
  out.limits = bench::Limits<double>{};
  // Known per-row delays: map each late row back to the state of then (bench_estimator.hpp).
  const auto& e = c.estimator;
  const double group_delay_s[bench::kRowCount] = {e.position_delay_s, e.velocity_delay_s, e.acceleration_delay_s,
                                                  e.position_delay_s, e.velocity_delay_s, e.acceleration_delay_s,
                                                  e.force_delay_s};
  const Eigen::Matrix<double, bench::kStateSize, bench::kStateSize> a_inv = out.model.a.inverse();
  out.delayed_c = out.model.c;
  out.history_gain.setZero();
  for (int j = 0; j < bench::kRowCount; ++j) {
    const long d = std::lround(group_delay_s[j] * c.loop.rate_hz);
    if (d > bench::kMaxRowDelay) {
      throw ConfigError("estimator per-row delay of " + std::to_string(d) + " ticks exceeds the " +
                        std::to_string(bench::kMaxRowDelay) + " the core compensates (loop.rate_hz " +
                        std::to_string(c.loop.rate_hz) + ")");
    }
    out.row_delay_ticks[j] = static_cast<int>(d);
    Eigen::Matrix<double, 1, bench::kStateSize> row = out.model.c.row(j);  // C_j A^-m, m = 0..d
    for (long m = 1; m <= d; ++m) {
      row = row * a_inv;
      // u_{k-i} with i = d - m enters as -C_j A^-(d-i) B = -C_j A^-m B.
      out.history_gain(j, static_cast<Eigen::Index>(d - m)) = -(row * out.model.b)(0, 0);
    }
    out.delayed_c.row(j) = row;
    out.history_gain(j, static_cast<Eigen::Index>(d)) += out.model.d(j, 0);
  }
  return out;
}

}  // namespace lucid::estimator
