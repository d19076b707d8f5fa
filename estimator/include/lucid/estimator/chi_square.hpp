// SPDX-License-Identifier: MIT
#pragma once
// The chi-square quantile for the NIS gates: the CDF P(k/2, x/2), the regularised lower
// incomplete gamma function, by its series P(a, y) = e^{-y} y^a sum_n y^n / Gamma(a + n + 1),
// inverted by bisection. Portable (no heap, no exceptions): the board computes its gates from a
// CONFIG with it, once, off the loop's path.

#include <algorithm>
#include <cmath>

namespace lucid::estimator {

/// Quantile of the chi-square distribution with `dof` degrees of freedom.
[[nodiscard]] inline double chi_square_quantile(int dof, double probability) {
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

}  // namespace lucid::estimator
