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

// Batch means (fit_block_variance) against series whose mean over T has a known variance:
// white noise of std s sampled every dt gives s^2 dt / T; the difference quotient of a bounded
// white x, (x_{k+1} - x_k) / dt, has a mean over T of (x_end - x_start) / T, variance
// 2 var(x) / T^2. 200 s of each: 20 blocks of 10 s, so each pooled variance is within about
// sqrt(2 / 20) = 32 % at the longest block and 7 % at the shortest; the fit over five lengths
// is held to 25 %.
struct BlockSeries {
  static constexpr double kDt = 1e-3;
  static constexpr Eigen::Index kRows = 200000;
  static Eigen::VectorXd make(double white_std, double bounded_std, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> unit(0.0, 1.0);
    Eigen::VectorXd f(kRows);
    double x = bounded_std * unit(rng);
    for (Eigen::Index k = 0; k < kRows; ++k) {
      const double next = bounded_std * unit(rng);
      f(k) = white_std * unit(rng) + (next - x) / kDt;
      x = next;
    }
    return f;
  }
  static BlockVariance fit(const Eigen::VectorXd& f) {
    return fit_block_variance({f}, {kDt}, 0.0, {0.5, 1.0, 2.0, 5.0, 10.0}, 8);
  }
};

TEST(CalibrationFits, BatchMeansOfWhiteNoiseGiveTheWhiteTermAlone) {
  const double s = 2.0;
  const BlockVariance v = BlockSeries::fit(BlockSeries::make(s, 0.0, 21));
  ASSERT_TRUE(v.fitted);
  ASSERT_EQ(v.rows.size(), 5U);
  EXPECT_EQ(v.rows.back().blocks, 20U);
  const double white = s * s * BlockSeries::kDt;
  EXPECT_NEAR(v.white_n2_s, white, 0.25 * white);
  EXPECT_LT(v.bounded_n2_s2 / 0.5, 0.25 * v.white_n2_s) << "the 1/T^2 term stays small even at 0.5 s";
}

TEST(CalibrationFits, BatchMeansOfABoundedIntegralGiveTheOneOverTSquaredTerm) {
  const double sx = 0.5;
  const BlockVariance v = BlockSeries::fit(BlockSeries::make(0.0, sx, 22));
  ASSERT_TRUE(v.fitted);
  const double bounded = 2.0 * sx * sx;
  EXPECT_NEAR(v.bounded_n2_s2, bounded, 0.25 * bounded) << [&] {
    std::string t;
    for (const auto& r : v.rows) t += std::to_string(r.block_s) + ":" + std::to_string(r.variance) + " ";
    return t + " white " + std::to_string(v.white_n2_s);
  }();
  EXPECT_LT(v.white_n2_s / 2.0, 0.25 * v.bounded_n2_s2 / 4.0) << "the white term stays small even at 2 s";
  // ... but not below half the 1/T^2 term's variance at the longest block (10 s) times 10 s:
  // beyond the data a long mean must not look exact.
  EXPECT_GE(v.white_n2_s, 0.5 * v.bounded_n2_s2 / 10.0 - 1e-15);
  EXPECT_GT(v.white_n2_s, 0.0);
}

TEST(CalibrationFits, BatchMeansOfBothGiveBothTerms) {
  // s^2 dt = 1 N^2 s and 2 var(x) = 5 N^2 s^2: the terms cross at T = 5 s, inside the lengths.
  const double s = std::sqrt(1.0 / BlockSeries::kDt), sx = std::sqrt(2.5);
  const BlockVariance v = BlockSeries::fit(BlockSeries::make(s, sx, 23));
  ASSERT_TRUE(v.fitted);
  EXPECT_NEAR(v.white_n2_s, 1.0, 0.25);
  EXPECT_NEAR(v.bounded_n2_s2, 5.0, 1.25);
  for (const auto& r : v.rows) EXPECT_NEAR(v.model(r.block_s), r.variance, 0.35 * r.variance) << r.block_s << " s";
}

TEST(CalibrationFits, BatchMeansNeedTwoBlockLengthsWithEnoughBlocks) {
  const Eigen::VectorXd f = BlockSeries::make(1.0, 0.0, 24).head(12000);  // 12 s: 2 s has 6 blocks, 1 s has 12
  const BlockVariance two = fit_block_variance({f}, {BlockSeries::kDt}, 0.0, {0.5, 1.0, 2.0}, 8);
  EXPECT_TRUE(two.fitted);
  EXPECT_EQ(two.rows.size(), 2U);
  const BlockVariance one = fit_block_variance({f}, {BlockSeries::kDt}, 0.0, {1.0, 2.0}, 8);
  EXPECT_FALSE(one.fitted);
  EXPECT_EQ(one.white_n2_s, 0.0);
  EXPECT_EQ(one.bounded_n2_s2, 0.0);
  // Two series pool their blocks: 2 s then has 12.
  const BlockVariance pooled = fit_block_variance({f, f}, {BlockSeries::kDt, BlockSeries::kDt}, 0.0, {1.0, 2.0}, 8);
  EXPECT_TRUE(pooled.fitted);
  EXPECT_FALSE(fit_block_variance({f}, {0.0}, 0.0, {0.5, 1.0}, 8).fitted) << "no sampling period, no blocks";
  // A missing value costs the blocks that hold it, not the whole length.
  Eigen::VectorXd gap = f;
  gap(100) = std::nan("");
  const BlockVariance holed = fit_block_variance({gap}, {BlockSeries::kDt}, 0.0, {0.5, 1.0, 2.0}, 8);
  ASSERT_TRUE(holed.fitted);
  ASSERT_EQ(holed.rows.size(), 2U);
  EXPECT_EQ(holed.rows[0].blocks, two.rows[0].blocks - 1);
  EXPECT_TRUE(std::isfinite(holed.white_n2_s));
}

}  // namespace
}  // namespace lucid::analysis
