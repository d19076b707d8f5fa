// SPDX-License-Identifier: MIT
#pragma once
// Host-side wiring: the attachment-agnostic estimator's configuration from lucid's SystemConfig
// (its [calibration] section, written by `lucid calibrate`).

#include "lucid/config/config.hpp"
#include "lucid/estimator/agnostic_model.hpp"

namespace lucid::estimator {

/// Discretised for a filter stepping every dt_s seconds (exact ZOH + Van Loan).
[[nodiscard]] agnostic::Config<double> agnostic_config(const SystemConfig& c, double dt_s);

}  // namespace lucid::estimator
