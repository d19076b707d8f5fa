// SPDX-License-Identifier: MIT
#pragma once
// Host wiring of the EKF models (interaction_ekf.hpp) from lucid's config:
//   bench_human_model  linear spring, nothing adapts, the human-force model row on (3a)
//   adaptive           linear spring; stiffness scale, damping and offset adapt (3d)
//   nonlinear          estimator.spring_model's shape; its scale, damping and offset adapt (3e)

#include "lucid/config/config.hpp"
#include "lucid/estimator/interaction_ekf.hpp"

namespace lucid::estimator {

/// True for the models this file configures.
[[nodiscard]] bool is_ekf_model(const std::string& model);

/// The EKF of estimator.model (one of the three above); throws ConfigError otherwise.
[[nodiscard]] ekf::Config<double> ekf_config(const SystemConfig& c);

}  // namespace lucid::estimator
