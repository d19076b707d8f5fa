// SPDX-License-Identifier: MIT
// The calibration fits against data made from known coefficients: exact data gives them back
// to rounding, noisy data (seeded) within the noise's reach, a collinear design does not blow
// up, and the strap fit recovers K, c and the offset.
#include "lucid/analysis/calibration_fits.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace lucid::analysis {
namespace {

constexpr double kVc = 1e-3;  // Coulomb smoothing velocity, m/s

struct Signals {
  Eigen::VectorXd xdd_r, xd_r, f_r, f_i;
};

/// A robot with m = 16.2 kg, b = 12 N s/m, F_c = 3.5 N, f_0 = -0.8 N under a varied motion.
Signals robot(int n, double noise_n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_n);
  Signals s{Eigen::VectorXd(n), Eigen::VectorXd(n), Eigen::VectorXd(n), Eigen::VectorXd(n)};
  for (int k = 0; k < n; ++k) {
    const double t = k * 2e-4;
    s.xd_r(k) = 0.3 * std::sin(2.0 * M_PI * 0.7 * t) + 0.05 * std::sin(2.0 * M_PI * 5.3 * t);
    s.xdd_r(k) = 0.3 * 2.0 * M_PI * 0.7 * std::cos(2.0 * M_PI * 0.7 * t) + 2.0 * std::cos(2.0 * M_PI * 3.1 * t);
    s.f_i(k) = 20.0 * std::sin(2.0 * M_PI * 1.1 * t);
    s.f_r(k) = s.f_i(k) + 16.2 * s.xdd_r(k) + 12.0 * s.xd_r(k) + 3.5 * std::tanh(s.xd_r(k) / kVc) - 0.8 + noise(rng);
  }
  return s;
}

TEST(CalibrationFits, ExactRobotDataGivesTheCoefficientsBack) {
  const Signals s = robot(20000, 0.0, 1);
  const RobotDynamicsFit f = fit_robot_dynamics(s.xdd_r, s.xd_r, s.f_r, s.f_i, kVc);
  EXPECT_NEAR(f.mass_kg, 16.2, 1e-9);
  EXPECT_NEAR(f.viscous_n_s_per_m, 12.0, 1e-8);
  EXPECT_NEAR(f.coulomb_n, 3.5, 1e-8);
  EXPECT_NEAR(f.offset_n, -0.8, 1e-8);
  EXPECT_LT(f.fit.residual_rms, 1e-9);
  EXPECT_NEAR(f.fit.r_squared, 1.0, 1e-12);
  EXPECT_EQ(f.fit.samples, 20000U);
}

TEST(CalibrationFits, NoisyRobotDataIsFitWithinTheNoise) {
  const Signals s = robot(20000, 0.5, 7);
  const RobotDynamicsFit f = fit_robot_dynamics(s.xdd_r, s.xd_r, s.f_r, s.f_i, kVc);
  EXPECT_NEAR(f.mass_kg, 16.2, 0.01);
  EXPECT_NEAR(f.viscous_n_s_per_m, 12.0, 0.5);
  EXPECT_NEAR(f.coulomb_n, 3.5, 0.1);
  EXPECT_NEAR(f.offset_n, -0.8, 0.05);
  EXPECT_NEAR(f.fit.residual_rms, 0.5, 0.02);  // the noise, not more
}

TEST(CalibrationFits, ACollinearColumnGetsNoWeightInsteadOfBlowingUp) {
  // Two identical columns: the rank-revealing QR keeps the prediction exact and finite.
  Eigen::MatrixXd a(100, 2);
  Eigen::VectorXd y(100);
  for (int k = 0; k < 100; ++k) {
    a(k, 0) = a(k, 1) = k * 0.1;
    y(k) = 3.0 * k * 0.1;
  }
  const LinearFit f = least_squares(a, y);
  EXPECT_TRUE(f.coef.allFinite());
  EXPECT_NEAR(f.coef.sum(), 3.0, 1e-9);
  EXPECT_LT(f.residual_rms, 1e-9);
}

TEST(CalibrationFits, AConstantTargetHasNoExplainedVariance) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Ones(10, 1);
  const Eigen::VectorXd y = Eigen::VectorXd::Constant(10, 2.5);
  const LinearFit f = least_squares(a, y);
  EXPECT_NEAR(f.coef(0), 2.5, 1e-12);
  EXPECT_EQ(f.r_squared, 0.0);  // SS_tot = 0: reported as 0, not NaN
}

TEST(CalibrationFits, TheStrapFitRecoversStiffnessDampingAndOffset) {
  const int n = 5000;
  Eigen::VectorXd u(n), ud(n), fi(n);
  for (int k = 0; k < n; ++k) {
    const double t = k * 2e-4;
    u(k) = 0.002 * std::sin(2.0 * M_PI * 1.3 * t);
    ud(k) = 0.002 * 2.0 * M_PI * 1.3 * std::cos(2.0 * M_PI * 1.3 * t) + 0.001 * std::sin(2.0 * M_PI * 9.0 * t);
    fi(k) = 10000.0 * u(k) + 175.0 * ud(k) + 1.5;
  }
  const StrapFit s = fit_strap(u, ud, fi);
  EXPECT_NEAR(s.stiffness_n_per_m, 10000.0, 1e-6);
  EXPECT_NEAR(s.damping_n_s_per_m, 175.0, 1e-7);
  EXPECT_NEAR(s.offset_n, 1.5, 1e-9);
}

TEST(CalibrationFits, TheIntegralTimeScaleOfASineIsOneOverItsAngularFrequency) {
  // rho(tau) = cos(w tau): first zero at pi / (2 w), its integral up to there sin(pi/2) / w.
  const double dt = 1e-3, w = 2.0 * M_PI * 0.8;
  Eigen::VectorXd x(200000);  // 200 s: the finite-record bias of rho is below 1e-3
  for (Eigen::Index k = 0; k < x.size(); ++k) x(k) = 3.0 + 12.0 * std::sin(w * static_cast<double>(k) * dt);
  EXPECT_NEAR(integral_time_scale_s(x, dt, 10.0), 1.0 / w, 2e-3 / w);
}

TEST(CalibrationFits, WhiteNoiseHasHalfASampleAndItsMeanTheTextbookVariance) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, 2.0);
  const double dt = 2e-4;
  Eigen::VectorXd x(100000);
  for (Eigen::Index k = 0; k < x.size(); ++k) x(k) = noise(rng);
  const double t_int = integral_time_scale_s(x, dt, 1.0);
  // 2 T_int var / T is the variance of a mean over T: for white noise var / n, so T_int = dt / 2
  // (a few lags of sampling noise before the first negative one can add up to ~2 / sqrt(n) each).
  EXPECT_NEAR(t_int, dt / 2.0, 0.05 * dt);
}

TEST(CalibrationFits, AConstantOrTooShortSignalHasNoTimeScale) {
  EXPECT_EQ(integral_time_scale_s(Eigen::VectorXd::Constant(100, 4.0), 1e-3, 1.0), 0.0);
  EXPECT_EQ(integral_time_scale_s(Eigen::VectorXd::Constant(1, 4.0), 1e-3, 1.0), 0.0);
  Eigen::VectorXd ramp = Eigen::VectorXd::LinSpaced(1000, 0.0, 1.0);  // never decorrelates within the cap
  EXPECT_LE(integral_time_scale_s(ramp, 1e-3, 0.05), 0.05 + 1e-12);
}

}  // namespace
}  // namespace lucid::analysis
