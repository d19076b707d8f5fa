// SPDX-License-Identifier: MIT
#include "lucid/estimator/bench_setup.hpp"

#include <Eigen/LU>  // inverse()
#include <cmath>
#include <map>

#include "lucid/estimator/bench_config.hpp"

namespace lucid::estimator {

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
  const uint32_t use_bits = measurement_bits(c.estimator.measurements);
  if ((use_bits & sensor_bit::kXr) == 0U) {
    throw ConfigError("estimator.measurements must include \"x_r\" (the bench model needs the robot position)");
  }
  const auto& e = c.estimator;
  bench::Config<double> out =
      bench::make_config<double>({bench_physical(c), bench_noise(c), c.loop.rate_hz, use_bits, e.initial_force_std_n,
                                  e.nis_gate_probability, e.stale_after_s, e.measurement_delay_s});
  // Known per-row delays: map each late row back to the state of then (bench_estimator.hpp).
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
