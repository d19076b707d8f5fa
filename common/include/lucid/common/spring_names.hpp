// SPDX-License-Identifier: MIT
#pragma once
// Host side: config names of the spring shapes (coupling.spring, estimator.ekf_spring).

#include <stdexcept>
#include <string>

#include "lucid/core/spring.hpp"

namespace lucid::estimator {

/// "linear" | "cubic" | "quintic" | "log"; anything else throws std::invalid_argument naming it
/// (the config schema has already restricted the value, so this is a programming error).
[[nodiscard]] inline SpringShape spring_shape(const std::string& name) {
  if (name == "linear") return SpringShape::kLinear;
  if (name == "cubic") return SpringShape::kCubic;
  if (name == "quintic") return SpringShape::kQuintic;
  if (name == "log") return SpringShape::kLog;
  throw std::invalid_argument("spring shape '" + name + "' is not one of: linear, cubic, quintic, log");
}

}  // namespace lucid::estimator
