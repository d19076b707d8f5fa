// SPDX-License-Identifier: MIT
// The doubling-algorithm DARE against the closed-form scalar solution and the converged
// Riccati recursion of the time-varying filter; the constant-gain filter against the full one.
#include "lucid/estimator/steady_state.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "lucid/estimator/bench_model.hpp"

namespace lucid::estimator {
namespace {

TEST(SteadyState, ScalarDareIsClosedForm) {
  LinearModel<double, 1, 1, 1> m;
  m.a(0, 0) = 0.98;
  m.c(0, 0) = 2.0;
  m.q(0, 0) = 0.3;
  m.r(0, 0) = 0.7;
  const double a = 0.98, c = 2.0, q = 0.3, r = 0.7;
  const double bq = r - a * a * r - q * c * c;
  const double p = (-bq + std::sqrt(bq * bq + 4.0 * c * c * q * r)) / (2.0 * c * c);
  const auto d = solve_dare(m, 1U);
  ASSERT_EQ(d.status, DareStatus::kConverged);
  EXPECT_NEAR(d.p(0, 0), p, 1e-12);
  EXPECT_NEAR(d.gain(0, 0), p * c / (c * c * p + r), 1e-12);
}

using Bench = KalmanFilter<double, bench::kStateSize, bench::kInputSize, bench::kRowCount>;

TEST(SteadyState, BenchDareEqualsConvergedFilterAndSteadyFilterTracksIt) {
  const bench::Physical<double> p{16.0, 8.9, 10000.0, 175.0, 0.0};
  const bench::Noise<double> n{1e-6, 1e-3, 0.05, 0.5, 50.0, 0.02};
  const auto m = bench::discrete<double>(p, n, 2e-4);
  const uint32_t mask = (1U << bench::kRowXr) | (1U << bench::kRowXdR) | (1U << bench::kRowXh) |
                        (1U << bench::kRowXdH) | (1U << bench::kRowXddR) | (1U << bench::kRowXddH);
  const auto d = solve_dare(m, mask);
  ASSERT_EQ(d.status, DareStatus::kConverged);
  EXPECT_LT(d.iterations, 40);  // doubling: quadratic convergence

  Bench full;
  full.reset(Bench::State::Zero(), Bench::Covariance::Identity() * 1e-2);
  SteadyStateFilter<double, 5, 1, 7> steady(m, d.gain, mask);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> nd;
  Bench::State x = Bench::State::Zero();
  double max_diff = 0.0;
  for (int k = 0; k < 30000; ++k) {
    Bench::Input u;
    u(0) = 30.0 * std::sin(1e-3 * k);
    x = m.a * x + m.b * u;
    Bench::Measurement z = m.c * x + m.d * u;
    for (int j = 0; j < bench::kRowCount; ++j) z(j) += std::sqrt(m.r(j, j)) * nd(rng);
    full.predict(m, u);
    steady.predict(u);
    if (k == 20000) {
      // The a-priori covariance of the time-varying filter has converged to the DARE solution.
      for (int i = 0; i < 5; ++i) {
        for (int j = 0; j < 5; ++j) {
          EXPECT_NEAR(full.covariance()(i, j), d.p(i, j), 1e-6 * std::sqrt(d.p(i, i) * d.p(j, j))) << i << "," << j;
        }
      }
      steady.reset(full.state());
    }
    (void)full.update(m, z, u, mask);
    steady.update(z, u);
    if (k > 20000) max_diff = std::max(max_diff, std::fabs(full.state()(bench::kFh) - steady.state()(bench::kFh)));
  }
  EXPECT_LT(max_diff, 1e-6);  // same estimate of the human force, N
}

}  // namespace
}  // namespace lucid::estimator
