// SPDX-License-Identifier: MIT
#pragma once
// Strap spring shapes: the linear strap and the thesis's nonlinear ones (§3.2.1, Figs.
// 3.12-3.17: K u^3, K u^5, K log(u + 2)). Shared by the plant simulation (the true strap) and the
// nonlinear EKF (its model). Header-only, no heap.
//
// With deflection u = x_r - x_h and a reference deflection u0 (where every shape gives K u0):
//   linear   g(u) = K u
//   cubic    g(u) = K u0 (u/u0)^3
//   quintic  g(u) = K u0 (u/u0)^5
//   log      g(u) = K u0 sign(u) ln(1 + |u|/u0)
// The thesis's log(u + 2) is neither zero at rest nor defined for u <= -2; lucid uses the odd
// form with the same logarithmic growth, slope K at rest.

#include <cmath>
#include <cstdint>

namespace lucid::estimator {

enum class SpringShape : uint8_t { kLinear = 0, kCubic, kQuintic, kLog };

template <typename Scalar>
struct Spring {
  SpringShape shape = SpringShape::kLinear;
  Scalar stiffness_n_per_m = Scalar(1e4);  ///< K
  Scalar reference_m = Scalar(0.003);      ///< u0 of the nonlinear shapes

  /// g(u), N.
  [[nodiscard]] Scalar force(Scalar u) const {
    const Scalar v = u / reference_m;
    const Scalar k_u0 = stiffness_n_per_m * reference_m;
    switch (shape) {
      case SpringShape::kLinear:
        return stiffness_n_per_m * u;
      case SpringShape::kCubic:
        return k_u0 * v * v * v;
      case SpringShape::kQuintic:
        return k_u0 * v * v * v * v * v;
      case SpringShape::kLog:
        return k_u0 * (v < Scalar(0) ? -std::log1p(-v) : std::log1p(v));
    }
    return stiffness_n_per_m * u;
  }

  /// dg/du, N/m.
  [[nodiscard]] Scalar slope(Scalar u) const {
    const Scalar v = u / reference_m;
    switch (shape) {
      case SpringShape::kLinear:
        return stiffness_n_per_m;
      case SpringShape::kCubic:
        return Scalar(3) * stiffness_n_per_m * v * v;
      case SpringShape::kQuintic:
        return Scalar(5) * stiffness_n_per_m * v * v * v * v;
      case SpringShape::kLog:
        return stiffness_n_per_m / (Scalar(1) + std::fabs(v));
    }
    return stiffness_n_per_m;
  }
};

}  // namespace lucid::estimator
