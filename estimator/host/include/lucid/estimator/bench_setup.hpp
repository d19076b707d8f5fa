// SPDX-License-Identifier: MIT
#pragma once
// Host-side wiring: the bench estimator's configuration from lucid's SystemConfig.

#include "lucid/config/config.hpp"
#include "lucid/estimator/bench_estimator.hpp"
#include "lucid/estimator/chi_square.hpp"

namespace lucid::estimator {

/// sensor_bit::* set for the names in EstimatorParams::measurements.
[[nodiscard]] uint32_t measurement_bits(const std::vector<std::string>& names);

[[nodiscard]] bench::Physical<double> bench_physical(const SystemConfig& c);
[[nodiscard]] bench::Noise<double> bench_noise(const SystemConfig& c);
/// Discretised at the loop rate (exact ZOH + Van Loan).
[[nodiscard]] bench::Config<double> bench_config(const SystemConfig& c);

}  // namespace lucid::estimator
