// SPDX-License-Identifier: MIT
// The Kalman filter against hand-computed steps, the closed-form scalar DARE, an independent
// (non-Joseph, explicit-inverse) Riccati recursion, a reduced-dimension filter, and NIS
// statistics on a simulated linear system.
#include "lucid/estimator/kalman_filter.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <random>

#include "lucid/estimator/bench_model.hpp"

namespace lucid::estimator {
namespace {

using Scalar1 = KalmanFilter<double, 1, 1, 1>;

Scalar1::Model scalar_model(double a, double b, double q, double c, double r) {
  Scalar1::Model m;
  m.a(0, 0) = a;
  m.b(0, 0) = b;
  m.q(0, 0) = q;
  m.c(0, 0) = c;
  m.r(0, 0) = r;
  return m;
}

TEST(KalmanFilter, ScalarStepByHand) {
  const auto m = scalar_model(0.9, 0.5, 0.1, 1.0, 0.5);
  Scalar1 f;
  f.reset(Scalar1::State::Constant(1.0), Scalar1::Covariance::Constant(2.0));
  f.predict(m, Scalar1::Input::Constant(1.0));
  EXPECT_DOUBLE_EQ(f.state()(0), 1.4);
  EXPECT_DOUBLE_EQ(f.covariance()(0, 0), 0.81 * 2.0 + 0.1);
  const auto r = f.update(m, Scalar1::Measurement::Constant(2.0), Scalar1::Input::Zero(), 1U);
  const double p = 1.72, s = p + 0.5, k = p / s;
  EXPECT_EQ(r.status, UpdateStatus::kUpdated);
  EXPECT_EQ(r.dof, 1);
  EXPECT_NEAR(f.state()(0), 1.4 + k * 0.6, 1e-15);
  EXPECT_NEAR(f.covariance()(0, 0), (1 - k) * p, 1e-15);
  EXPECT_NEAR(r.nis, 0.6 * 0.6 / s, 1e-15);
}

TEST(KalmanFilter, ScalarSteadyStateEqualsClosedFormDare) {
  const double a = 0.98, c = 2.0, q = 0.3, r = 0.7;
  const auto m = scalar_model(a, 0.0, q, c, r);
  // a-priori DARE: c² p² + (r - a² r - q c²) p - q r = 0
  const double bq = r - a * a * r - q * c * c;
  const double p_dare = (-bq + std::sqrt(bq * bq + 4.0 * c * c * q * r)) / (2.0 * c * c);
  Scalar1 f;
  f.reset(Scalar1::State::Zero(), Scalar1::Covariance::Constant(100.0));
  for (int i = 0; i < 500; ++i) {
    f.predict(m, Scalar1::Input::Zero());
    if (i == 499) break;
    (void)f.update(m, Scalar1::Measurement::Zero(), Scalar1::Input::Zero(), 1U);
  }
  EXPECT_NEAR(f.covariance()(0, 0), p_dare, 1e-12);
}

using Bench = KalmanFilter<double, bench::kStateSize, bench::kInputSize, bench::kRowCount>;

Bench::Model bench_model() {
  const bench::Physical<double> p{16.0, 8.9, 10000.0, 175.0, 0.0};
  const bench::Noise<double> n{1e-6, 1e-3, 0.05, 0.5, 50.0, 0.02};
  return bench::discrete<double>(p, n, 2e-4);
}

constexpr uint32_t row_mask(std::initializer_list<int> rows) {
  uint32_t m = 0;
  for (const int r : rows) m |= 1U << static_cast<unsigned>(r);
  return m;
}

TEST(KalmanFilter, BenchCovarianceConvergesToIndependentRiccatiSolution) {
  const auto m = bench_model();
  const uint32_t mask =
      row_mask({bench::kRowXr, bench::kRowXdR, bench::kRowXddR, bench::kRowXh, bench::kRowXdH, bench::kRowXddH});
  // Reference: P⁺ = P - P Cᵀ (C P Cᵀ + R)⁻¹ C P on the used rows, explicit inverse, iterated.
  Eigen::Matrix<double, 6, 5> c = m.c.topRows<6>();
  Eigen::Matrix<double, 6, 6> r = m.r.topLeftCorner<6, 6>();
  Eigen::Matrix<double, 5, 5> p = Eigen::Matrix<double, 5, 5>::Identity();
  for (int i = 0; i < 20000; ++i) {
    p = m.a * p * m.a.transpose() + m.q;
    const Eigen::Matrix<double, 6, 6> s = c * p * c.transpose() + r;
    p = p - p * c.transpose() * s.inverse() * c * p;
  }
  Bench f;
  f.reset(Bench::State::Zero(), Bench::Covariance::Identity());
  for (int i = 0; i < 20000; ++i) {
    f.predict(m, Bench::Input::Zero());
    const auto res = f.update(m, Bench::Measurement::Zero(), Bench::Input::Zero(), mask);
    ASSERT_EQ(res.status, UpdateStatus::kUpdated);
  }
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      const double scale = std::sqrt(p(i, i) * p(j, j));
      EXPECT_NEAR(f.covariance()(i, j), p(i, j), 1e-6 * scale) << i << "," << j;
    }
  }
}

TEST(KalmanFilter, MaskedUpdateEqualsReducedFilter) {
  const auto m = bench_model();
  KalmanFilter<double, 5, 1, 2> reduced;
  KalmanFilter<double, 5, 1, 2>::Model rm;
  rm.a = m.a;
  rm.b = m.b;
  rm.q = m.q;
  rm.c.row(0) = m.c.row(bench::kRowXr);
  rm.c.row(1) = m.c.row(bench::kRowXddR);
  rm.d.row(0) = m.d.row(bench::kRowXr);
  rm.d.row(1) = m.d.row(bench::kRowXddR);
  rm.r.setZero();
  rm.r(0, 0) = m.r(bench::kRowXr, bench::kRowXr);
  rm.r(1, 1) = m.r(bench::kRowXddR, bench::kRowXddR);
  Bench full;
  Bench::Covariance p0 = Bench::Covariance::Identity() * 0.01;
  full.reset(Bench::State::Zero(), p0);
  reduced.reset(Bench::State::Zero(), p0);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> nd;
  for (int k = 0; k < 200; ++k) {
    Bench::Input u;
    u(0) = 10.0 * std::sin(0.01 * k);
    Bench::Measurement z = Bench::Measurement::Constant(std::nan(""));  // unused rows may be NaN
    z(bench::kRowXr) = 1e-4 * nd(rng);
    z(bench::kRowXddR) = 0.1 * nd(rng);
    full.predict(m, u);
    reduced.predict(rm, u);
    (void)full.update(m, z, u, row_mask({bench::kRowXr, bench::kRowXddR}));
    (void)reduced.update(rm, Eigen::Vector2d(z(bench::kRowXr), z(bench::kRowXddR)), u, 3U);
  }
  EXPECT_LT((full.state() - reduced.state()).norm(), 1e-12 * (1 + reduced.state().norm()));
  EXPECT_LT((full.covariance() - reduced.covariance()).norm(), 1e-12 * reduced.covariance().norm());
}

TEST(KalmanFilter, CompactUpdateEqualsTheMaskedOne) {
  // CompactRows = 4 solves 4-row updates at compile-time size; other row counts take the full
  // masked path. Both must give the masked filter's numbers (to rounding), gating and NIS too.
  const auto m = bench_model();
  KalmanFilter<double, 5, 1, 7, 4> compact;
  Bench full;
  const Bench::Covariance p0 = Bench::Covariance::Identity() * 0.01;
  compact.reset(Bench::State::Zero(), p0);
  full.reset(Bench::State::Zero(), p0);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> nd;
  const uint32_t four = row_mask({bench::kRowXr, bench::kRowXdR, bench::kRowXh, bench::kRowXdH});
  const uint32_t six = four | row_mask({bench::kRowXddR, bench::kRowXddH});
  int compact_updates = 0;
  for (int k = 0; k < 300; ++k) {
    Bench::Input u;
    u(0) = 10.0 * std::sin(0.01 * k);
    Bench::Measurement z;
    for (int j = 0; j < 7; ++j) z(j) = 1e-3 * nd(rng);
    const uint32_t mask = k % 12 == 0 ? six : four;
    compact_updates += mask == four ? 1 : 0;
    full.predict(m, u);
    compact.predict(m, u);
    const double gate = k == 150 ? 1e-9 : 0.0;  // one gated update
    const auto a = full.update(m, z, u, mask, gate);
    const auto b = compact.update(m, z, u, mask, gate);
    ASSERT_EQ(a.status, b.status) << k;
    ASSERT_EQ(a.dof, b.dof) << k;
    ASSERT_NEAR(a.nis, b.nis, 1e-9 * (1 + a.nis)) << k;
    ASSERT_LT((full.last_gain() - compact.last_gain()).norm(), 1e-9 * (1 + full.last_gain().norm())) << k;
  }
  EXPECT_GT(compact_updates, 250);
  EXPECT_LT((full.state() - compact.state()).norm(), 1e-12 * (1 + full.state().norm()));
  EXPECT_LT((full.covariance() - compact.covariance()).norm(), 1e-12 * full.covariance().norm());
}

TEST(KalmanFilter, NisIsChiSquareOnAConsistentModel) {
  // Simulate the exact discrete model with its own Q and R: the NIS must average to the
  // number of measurement rows.
  const auto m = bench_model();
  const uint32_t mask = row_mask({bench::kRowXr, bench::kRowXddR, bench::kRowXh, bench::kRowXddH});
  const Eigen::LLT<Bench::Covariance> q_chol(m.q + Bench::Covariance::Identity() * 1e-30);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> nd;
  Bench::State x = Bench::State::Zero();
  Bench f;
  f.reset(x, Bench::Covariance::Identity() * 1e-6);
  double nis_sum = 0.0;
  int n = 0;
  for (int k = 0; k < 40000; ++k) {
    Bench::Input u;
    u(0) = 20.0 * std::sin(2e-3 * k);
    Bench::State w;
    for (int i = 0; i < 5; ++i) w(i) = nd(rng);
    x = m.a * x + m.b * u + q_chol.matrixL() * w;
    Bench::Measurement z = m.c * x + m.d * u;
    for (int j = 0; j < bench::kRowCount; ++j) z(j) += std::sqrt(m.r(j, j)) * nd(rng);
    f.predict(m, u);
    const auto r = f.update(m, z, u, mask);
    if (k > 2000) {
      nis_sum += r.nis;
      ++n;
    }
  }
  EXPECT_NEAR(nis_sum / n, 4.0, 0.1);
}

TEST(KalmanFilter, GateRejectsOutlierAndKeepsState) {
  const auto m = scalar_model(1.0, 0.0, 0.0, 1.0, 1.0);
  Scalar1 f;
  f.reset(Scalar1::State::Zero(), Scalar1::Covariance::Constant(1.0));
  const auto r = f.update(m, Scalar1::Measurement::Constant(100.0), Scalar1::Input::Zero(), 1U, 25.0);
  EXPECT_EQ(r.status, UpdateStatus::kGated);
  EXPECT_NEAR(r.nis, 100.0 * 100.0 / 2.0, 1e-9);
  EXPECT_EQ(f.state()(0), 0.0);
  EXPECT_EQ(f.covariance()(0, 0), 1.0);
}

TEST(KalmanFilter, NonPositiveInnovationCovarianceIsReported) {
  const auto m = scalar_model(1.0, 0.0, 0.0, 1.0, -5.0);
  Scalar1 f;
  f.reset(Scalar1::State::Zero(), Scalar1::Covariance::Constant(1.0));
  const auto r = f.update(m, Scalar1::Measurement::Constant(1.0), Scalar1::Input::Zero(), 1U);
  EXPECT_EQ(r.status, UpdateStatus::kNotPositive);
  EXPECT_EQ(f.state()(0), 0.0);
}

TEST(KalmanFilter, EmptyMaskDoesNothing) {
  const auto m = scalar_model(1.0, 0.0, 0.0, 1.0, 1.0);
  Scalar1 f;
  f.reset(Scalar1::State::Constant(3.0), Scalar1::Covariance::Constant(1.0));
  const auto r = f.update(m, Scalar1::Measurement::Constant(100.0), Scalar1::Input::Zero(), 0U);
  EXPECT_EQ(r.status, UpdateStatus::kNoMeasurement);
  EXPECT_EQ(f.state()(0), 3.0);
}

}  // namespace
}  // namespace lucid::estimator
