// SPDX-License-Identifier: MIT
// The robot-force filter (thesis Appendix B) on a robot alone driven by a known force: the
// reference is the analytic double integral of that force. Position only, then position and
// a noisy force sensor (which must help).
#include "lucid/estimator/robot_force_filter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace lucid::estimator::robot_force {
namespace {

constexpr double kMass = 16.0, kDt = 2e-4;
constexpr double kF1 = 40.0, kW1 = 2 * M_PI * 0.8, kF2 = 15.0, kW2 = 2 * M_PI * 3.1;

double force(double t) { return kF1 * std::sin(kW1 * t) + kF2 * std::sin(kW2 * t); }
// x(t) = double integral of f/m with x(0) = x'(0) = 0 (the sine integrals in closed form).
double position(double t) {
  return (kF1 / (kMass * kW1)) * (t - std::sin(kW1 * t) / kW1) + (kF2 / (kMass * kW2)) * (t - std::sin(kW2 * t) / kW2);
}

// Q chosen by a scan over jerk 10..1000, force rate 100..10000 (best position-only RMSE).
Params<double> params() { return {kMass, 1e-6, 1e-3, 0.05, 2.0, 5.0, 10.0, 100.0}; }

double run(bool with_force_sensor, double* nan_rejected = nullptr) {
  Estimator<double> est(discrete(params(), kDt), 100.0);
  std::mt19937 rng(7);  // seeded
  std::normal_distribution<double> pos_noise(0.0, 1e-6), force_noise(0.0, 2.0);
  double se = 0.0;
  int n = 0, rejected = 0;
  for (int k = 0; k < 25000; ++k) {
    const double t = k * kDt;
    const double x = std::round((position(t) + pos_noise(rng)) / 1e-6) * 1e-6;  // 1 um encoder
    double f = with_force_sensor ? force(t) + force_noise(rng) : std::nan("");
    if (nan_rejected != nullptr && k == 12000) f = std::numeric_limits<double>::infinity();
    Output<double> out{};
    est.step({x, std::nan(""), std::nan(""), f}, out);
    rejected += out.rejected ? 1 : 0;
    if (t > 1.0) {
      se += (out.f_r - force(t)) * (out.f_r - force(t));
      ++n;
    }
  }
  if (nan_rejected != nullptr) *nan_rejected = rejected;
  return std::sqrt(se / n);
}

TEST(RobotForceFilter, EstimatesTheActuatorForceFromThePositionAlone) {
  // Force from a 1 um encoder alone is a double differentiation: ~2 N of a 30 N RMS force.
  const double rmse = run(false);
  EXPECT_LT(rmse, 3.0) << "of a " << std::hypot(kF1, kF2) / std::sqrt(2.0) << " N RMS force";
}

TEST(RobotForceFilter, AForceSensorHelps) { EXPECT_LT(run(true), 0.8 * run(false)); }

TEST(RobotForceFilter, RejectsANonFiniteForceSample) {
  double rejected = 0;
  const double rmse = run(true, &rejected);
  EXPECT_EQ(rejected, 1);
  EXPECT_LT(rmse, 2.0);
}

TEST(RobotForceFilter, DiscretisationIsExact) {
  // A = e^{A_c dt} for the chain x -> xd -> xdd: the Taylor series terminates.
  const auto m = discrete(params(), kDt);
  EXPECT_NEAR(m.a(kXr, kXdR), kDt, 1e-15);
  EXPECT_NEAR(m.a(kXr, kXddR), 0.5 * kDt * kDt, 1e-18);
  EXPECT_NEAR(m.a(kXdR, kXddR), kDt, 1e-15);
  EXPECT_DOUBLE_EQ(m.a(kFr, kFr), 1.0);
  // Q of the force random walk: q^2 dt exactly.
  EXPECT_NEAR(m.q(kFr, kFr), 100.0 * 100.0 * kDt, 1e-9);
}

}  // namespace
}  // namespace lucid::estimator::robot_force
