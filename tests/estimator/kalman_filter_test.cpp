// SPDX-License-Identifier: MIT
// The Kalman filter against hand-computed steps, the closed-form scalar DARE, an independent
// (non-Joseph, explicit-inverse) Riccati recursion, a reduced-dimension filter, and NIS
// statistics on a simulated linear system.
#include "lucid/estimator/kalman_filter.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "lucid/estimator/agnostic_model.hpp"
#include "lucid/estimator/bench_config.hpp"
#include "lucid/estimator/bench_model.hpp"
#include "lucid/estimator/robot_force_filter.hpp"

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

// The row-wise update (uncorrelated rows) and the joint Cholesky solve of the same rows, both
// against the joint solve in long double: the same NIS, dof and gate decision, and the same
// state and covariance to rounding (the row-wise pass is not allowed to be the less accurate).
TEST(KalmanFilter, RowWiseUpdateEqualsTheJointSolve) {
  using Long = KalmanFilter<long double, 5, 1, 7>;
  const auto m = bench_model();
  const Long::Model ml{m.a.cast<long double>(), m.b.cast<long double>(), m.c.cast<long double>(),
                       m.d.cast<long double>(), m.q.cast<long double>(), m.r.cast<long double>()};
  Bench rowwise, joint;
  Long reference;
  const Bench::Covariance p0 = Bench::Covariance::Identity() * 1e-6;
  rowwise.reset(Bench::State::Zero(), p0);
  joint.reset(Bench::State::Zero(), p0);
  reference.reset(Long::State::Zero(), p0.cast<long double>());
  std::mt19937_64 rng(11);
  std::normal_distribution<double> nd;
  const uint32_t four = row_mask({bench::kRowXr, bench::kRowXdR, bench::kRowXh, bench::kRowXdH});
  const uint32_t six = four | row_mask({bench::kRowXddR, bench::kRowXddH});
  const uint32_t all = six | row_mask({bench::kRowFi});
  int gated = 0;
  double rowwise_x = 0, joint_x = 0, rowwise_p = 0, joint_p = 0;  // largest relative errors
  for (int k = 0; k < 3000; ++k) {
    Bench::Input u;
    u(0) = 10.0 * std::sin(0.01 * k);
    Bench::Measurement z;
    for (int j = 0; j < 7; ++j) z(j) = 1e-3 * nd(rng) + 0.01 * std::sin(0.003 * k);
    const uint32_t mask = k % 12 == 0 ? six : (k % 17 == 0 ? all : four);
    rowwise.predict(m, u);
    joint.predict(m, u);
    reference.predict(ml, u.cast<long double>());
    const double gate = k == 150 ? 1e-9 : 0.0;  // one gated update
    const auto a = joint.update_joint(z - m.c * joint.state() - m.d * u, m.c, m.r, mask, gate);
    const auto b = rowwise.update(m, z, u, mask, gate);
    (void)reference.update(ml, z.cast<long double>(), u.cast<long double>(), mask, static_cast<long double>(gate));
    gated += a.status == UpdateStatus::kGated ? 1 : 0;
    ASSERT_EQ(a.status, b.status) << k;
    ASSERT_EQ(a.dof, b.dof) << k;
    ASSERT_NEAR(a.nis, b.nis, 1e-9 * (1 + a.nis)) << k;
    const Bench::State x = reference.state().cast<double>();
    const Bench::Covariance p = reference.covariance().cast<double>();
    rowwise_x = std::max(rowwise_x, (rowwise.state() - x).norm() / (1e-3 + x.norm()));
    joint_x = std::max(joint_x, (joint.state() - x).norm() / (1e-3 + x.norm()));
    rowwise_p = std::max(rowwise_p, (rowwise.covariance() - p).norm() / p.norm());
    joint_p = std::max(joint_p, (joint.covariance() - p).norm() / p.norm());
  }
  std::printf(
      "largest relative error against long double: state row-wise %.2g joint %.2g, P row-wise %.2g joint %.2g\n",
      rowwise_x, joint_x, rowwise_p, joint_p);
  EXPECT_EQ(gated, 1);
  EXPECT_LT(rowwise_x, std::max(1e-12, 10 * joint_x));
  EXPECT_LT(rowwise_p, std::max(1e-14, 10 * joint_p));
  EXPECT_LT(rowwise_x, 1e-9);
  EXPECT_LT(rowwise_p, 1e-12);
}

// Correlated rows cannot be taken one at a time: update() must solve them jointly, which a
// row-wise pass that ignored the correlation would not reproduce.
TEST(KalmanFilter, CorrelatedRowsAreSolvedJointly) {
  using Two = KalmanFilter<double, 2, 1, 2>;
  Two::Model m;
  m.c = Eigen::Matrix2d::Identity();
  m.r << 1.0, 0.8, 0.8, 1.0;
  Two::Model diagonal = m;
  diagonal.r(0, 1) = diagonal.r(1, 0) = 0.0;
  const Two::Covariance p0 = Eigen::Vector2d(2.0, 3.0).asDiagonal();
  const Two::Measurement z(1.0, -0.5);
  Two f, independent;
  f.reset(Two::State::Zero(), p0);
  independent.reset(Two::State::Zero(), p0);
  (void)f.update(m, z, Two::Input::Zero(), 3U);
  (void)independent.update(diagonal, z, Two::Input::Zero(), 3U);
  // Reference: K = P (P + R)⁻¹, x = K z, P = (I - K) P, by explicit inverse.
  const Eigen::Matrix2d k = p0 * (p0 + m.r).inverse();
  EXPECT_LT((f.state() - k * z).norm(), 1e-14);
  EXPECT_LT((f.covariance() - (Eigen::Matrix2d::Identity() - k) * p0).norm(), 1e-14);
  EXPECT_GT((f.state() - independent.state()).norm(), 1e-3);
}

// The correlation structure taken at set-up decides like the scan of R: the same update,
// bit for bit, for every mask; and an index that says "correlated" makes it joint.
TEST(KalmanFilter, RowCorrelationIndexedAtSetUpMatchesTheScanOfR) {
  using Three = KalmanFilter<double, 2, 1, 3>;
  Three::Model m;
  m.c << 1.0, 0.0, 0.0, 1.0, 1.0, 1.0;
  m.r << 1.0, 0.0, 0.3, 0.0, 2.0, 0.0, 0.3, 0.0, 0.5;  // rows 0 and 2 correlated, row 1 not
  const RowCorrelation<3> rows = index_rows(m.r);
  EXPECT_TRUE(rows.known);
  EXPECT_EQ(rows.any, 0b101U);
  EXPECT_EQ(rows.with[0], 0b100U);
  EXPECT_EQ(rows.with[1], 0U);
  EXPECT_EQ(rows.with[2], 0b001U);
  EXPECT_TRUE(rows.uncorrelated(0b011U));
  EXPECT_TRUE(rows.uncorrelated(0b110U));
  EXPECT_FALSE(rows.uncorrelated(0b101U));
  EXPECT_FALSE(rows.uncorrelated(0b111U));
  const Three::Covariance p0 = Eigen::Vector2d(2.0, 3.0).asDiagonal();
  const Three::Measurement z(1.0, -0.5, 0.25);
  Three::Model indexed = m;
  indexed.rows = rows;
  for (uint32_t mask = 1; mask < 8U; ++mask) {
    Three scanned, fast;
    scanned.reset(Three::State::Zero(), p0);
    fast.reset(Three::State::Zero(), p0);
    const auto a = scanned.update(m, z, Three::Input::Zero(), mask);  // m.rows unknown: R scanned
    const auto b = fast.update(indexed, z, Three::Input::Zero(), mask);
    EXPECT_EQ(a.nis, b.nis) << "mask " << mask;
    EXPECT_EQ(scanned.state(), fast.state()) << "mask " << mask;
    EXPECT_EQ(scanned.covariance(), fast.covariance()) << "mask " << mask;
  }
  // The index is what update() goes by: one claiming R diagonal takes the rows one at a time,
  // which differs from the joint solve on correlated rows (so the index really is used).
  Three::Model lying = m;
  lying.rows = index_rows(Eigen::Matrix3d(Eigen::Vector3d(1.0, 2.0, 0.5).asDiagonal()));
  Three joint, rowwise;
  joint.reset(Three::State::Zero(), p0);
  rowwise.reset(Three::State::Zero(), p0);
  (void)joint.update(indexed, z, Three::Input::Zero(), 0b101U);
  (void)rowwise.update(lying, z, Three::Input::Zero(), 0b101U);
  EXPECT_GT((joint.state() - rowwise.state()).norm(), 1e-3);
}

// Every model factory indexes the R it sets, so no filter scans R on its hot path.
TEST(KalmanFilter, EveryModelFactoryIndexesItsR) {
  const auto expect_indexed = [](const auto& model, const char* name) {
    const auto fresh = index_rows(model.r);
    EXPECT_TRUE(model.rows.known) << name;
    EXPECT_EQ(model.rows.any, fresh.any) << name;
    for (int j = 0; j < static_cast<int>(model.r.rows()); ++j) EXPECT_EQ(model.rows.with[j], fresh.with[j]) << name;
  };
  expect_indexed(bench_model(), "bench::discrete");
  const bench::Settings<double> settings{
      {16.0, 8.9, 10000.0, 175.0, 0.0}, {1e-6, 1e-3, 0.05, 0.5, 50.0, 0.02}, 5000.0, 0x3FU, 50.0, 0.0, 0.01, 0.0};
  const auto config = bench::make_config<double>(settings);
  expect_indexed(config.model, "bench::make_config");
  expect_indexed(bench::cast_config<float>(config).model, "bench::cast_config<float>");
  const agnostic::Dynamics<double> dynamics{16.0, 5.0, 2.0, 0.01, 0.5};
  const agnostic::Noise<double> noise{1e-6, 1e-3, 0.05, 5.0, 3.0, 0.02, 100.0};
  expect_indexed(agnostic::discrete<double>(dynamics, noise, 2e-4), "agnostic::discrete");
  const robot_force::Params<double> params{16.0, 1e-6, 1e-3, 0.05, 0.5, 2.0, 10.0, 50.0};
  expect_indexed(robot_force::discrete<double>(params, 2e-4), "robot_force::discrete");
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

// predict() computes only the upper triangle of A P Aᵀ and mirrors it: the result must be the
// dense formula (with Q's symmetric part), checked in long double, and exactly symmetric.
TEST(KalmanFilter, PredictionIsTheDenseProductAndExactlySymmetric) {
  using Long = Eigen::Matrix<long double, 5, 5>;
  std::mt19937_64 rng(23);
  std::normal_distribution<double> nd;
  Bench::Model m;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      m.a(i, j) = (i == j ? 1.0 : 0.0) + 0.3 * nd(rng);
      m.q(i, j) = 1e-3 * nd(rng);  // deliberately not symmetric
    }
  }
  Bench::Covariance root;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) root(i, j) = nd(rng);
  }
  const Bench::Covariance p0 = root * root.transpose() + Bench::Covariance::Identity();
  Bench f;
  f.reset(Bench::State::Zero(), p0);
  f.predict(m, Bench::Input::Zero());
  const Long a = m.a.cast<long double>();
  const Long expected = a * p0.cast<long double>() * a.transpose() +
                        (m.q.cast<long double>() + m.q.transpose().cast<long double>()) * 0.5L;
  const Long got = f.covariance().cast<long double>();
  EXPECT_LT(static_cast<double>((got - expected).norm() / expected.norm()), 1e-14);
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) EXPECT_EQ(f.covariance()(i, j), f.covariance()(j, i)) << i << "," << j;
  }
}

// The row-wise update visits only a row's nonzero columns and corrects only P's upper triangle:
// P stays exactly symmetric, a NaN in a row of C is not skipped as a zero (it makes the update
// fail, committing nothing), and mask bits past the last row select nothing.
TEST(KalmanFilter, RowWiseUpdateKeepsPSymmetricAndTakesEveryNonzeroColumn) {
  const auto m = bench_model();
  const uint32_t four = row_mask({bench::kRowXr, bench::kRowXdR, bench::kRowXh, bench::kRowXdH});
  const uint32_t all = four | row_mask({bench::kRowXddR, bench::kRowXddH, bench::kRowFi});
  Bench f, g;
  f.reset(Bench::State::Zero(), Bench::Covariance::Identity() * 1e-4);
  g.reset(Bench::State::Zero(), Bench::Covariance::Identity() * 1e-4);
  std::mt19937_64 rng(29);
  std::normal_distribution<double> nd;
  for (int k = 0; k < 500; ++k) {
    Bench::Input u;
    u(0) = 5.0 * std::sin(0.02 * k);
    Bench::Measurement z;
    for (int j = 0; j < 7; ++j) z(j) = 1e-3 * nd(rng);
    const uint32_t mask = k % 7 == 0 ? all : four;
    f.predict(m, u);
    g.predict(m, u);
    const auto a = f.update(m, z, u, mask);
    const auto b = g.update(m, z, u, mask | (1U << 20U) | (1U << 31U));  // bits past row 6
    ASSERT_EQ(a.status, UpdateStatus::kUpdated) << k;
    ASSERT_EQ(b.dof, a.dof) << k;
    ASSERT_EQ(b.nis, a.nis) << k;
  }
  EXPECT_EQ(f.state(), g.state());
  EXPECT_EQ(f.covariance(), g.covariance());
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) EXPECT_EQ(f.covariance()(i, j), f.covariance()(j, i)) << i << "," << j;
  }

  Bench::Model broken = m;
  broken.c(bench::kRowXr, bench::kXh) = std::nan("");  // beside the row's 1
  const Bench::State x = f.state();
  const Bench::Covariance p = f.covariance();
  const auto r = f.update(broken, Bench::Measurement::Zero(), Bench::Input::Zero(), four);
  EXPECT_EQ(r.status, UpdateStatus::kNotPositive);
  EXPECT_EQ(f.state(), x);
  EXPECT_EQ(f.covariance(), p);
}

// reset() takes P0's symmetric part (propagate() and the row-wise update keep P symmetric by
// mirroring, so an asymmetric P0 would otherwise never be repaired), and a symmetric P0 bit for
// bit (the board's float run must equal the host's).
TEST(KalmanFilter, ResetTakesTheSymmetricPartOfP0) {
  Bench::Covariance p0;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) p0(i, j) = (i == j ? 2.0 : 0.0) + 0.1 * (i + 1) - 0.07 * j;
  }
  ASSERT_NE(p0(0, 1), p0(1, 0));
  Bench f;
  f.reset(Bench::State::Zero(), p0);
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) EXPECT_DOUBLE_EQ(f.covariance()(i, j), 0.5 * (p0(i, j) + p0(j, i))) << i << "," << j;
  }
  Bench::Covariance symmetric;
  for (int i = 0; i < 5; ++i) {
    for (int j = i; j < 5; ++j) symmetric(i, j) = symmetric(j, i) = p0(i, j) / 3.0;
  }
  f.reset(Bench::State::Zero(), symmetric);
  EXPECT_EQ(f.covariance(), symmetric);
}

// A variance below the smallest normal number (a subnormal S, or a subnormal R on the
// known-posterior path) has a reciprocal that overflows to Inf; the update must fail and commit
// nothing instead of writing NaN into the state.
template <typename Scalar>
void expect_subnormal_variance_refused() {
  using F = KalmanFilter<Scalar, 1, 1, 1>;
  typename F::Model m;
  m.c(0, 0) = Scalar(1);
  m.r(0, 0) = std::numeric_limits<Scalar>::denorm_min();
  m.rows = index_rows(m.r);
  F f;
  f.reset(F::State::Constant(Scalar(2)), F::Covariance::Zero());
  const auto a = f.update(m, F::Measurement::Constant(Scalar(3)), F::Input::Zero(), 1U);
  EXPECT_EQ(a.status, UpdateStatus::kNotPositive);
  EXPECT_EQ(f.state()(0), Scalar(2));
  EXPECT_EQ(f.covariance()(0, 0), Scalar(0));
  const auto b = f.update_known_posterior(F::Measurement::Constant(Scalar(1)), m.c, m.r, 1U, F::Covariance::Zero());
  EXPECT_EQ(b.status, UpdateStatus::kNotPositive);
  EXPECT_EQ(f.state()(0), Scalar(2));
  // The smallest normal variance is still a variance.
  m.r(0, 0) = std::numeric_limits<Scalar>::min();
  const auto c = f.update(m, F::Measurement::Constant(Scalar(3)), F::Input::Zero(), 1U);
  EXPECT_EQ(c.status, UpdateStatus::kUpdated);
  EXPECT_TRUE(f.state().allFinite());
}

// The joint solve (correlated rows): Cholesky takes a subnormal pivot, and its solves overflow.
template <typename Scalar>
void expect_subnormal_joint_variance_refused() {
  using F = KalmanFilter<Scalar, 1, 1, 2>;
  typename F::Model m;
  m.c.setZero();  // S = R
  m.r << std::numeric_limits<Scalar>::denorm_min(), Scalar(0), Scalar(0), Scalar(1);
  m.r(1, 0) = m.r(0, 1) = std::numeric_limits<Scalar>::denorm_min();  // correlated: the joint solve
  m.rows = index_rows(m.r);
  F f;
  f.reset(F::State::Constant(Scalar(2)), F::Covariance::Constant(Scalar(1)));
  const auto a = f.update(m, F::Measurement::Constant(Scalar(3)), F::Input::Zero(), 3U);
  EXPECT_EQ(a.status, UpdateStatus::kNotPositive);
  EXPECT_EQ(f.state()(0), Scalar(2));
  EXPECT_EQ(f.covariance()(0, 0), Scalar(1));
}

TEST(KalmanFilter, SubnormalVarianceFailsTheUpdateInsteadOfOverflowing) {
  expect_subnormal_variance_refused<double>();
  expect_subnormal_variance_refused<float>();
  expect_subnormal_joint_variance_refused<double>();
  expect_subnormal_joint_variance_refused<float>();
}

// Bits past the last row select nothing on every path that takes a mask: the row-wise update
// with R scanned (an EKF's R, a model not indexed) and the known-posterior update, which read R
// and C past their ends without the masking, and the joint solve (which only ever looked at
// rows below NZ).
TEST(KalmanFilter, MaskBitsPastTheLastRowSelectNothingOnEveryPath) {
  const auto m = bench_model();
  const uint32_t four = row_mask({bench::kRowXr, bench::kRowXdR, bench::kRowXh, bench::kRowXdH});
  const uint32_t high = ~((1U << 7U) - 1U);  // every bit past row 6
  Bench::Measurement nu;
  for (int j = 0; j < 7; ++j) nu(j) = 1e-3 * (j + 1);
  Bench::Covariance p0 = Bench::Covariance::Identity() * 1e-4;
  Bench f, g;

  f.reset(Bench::State::Zero(), p0);
  g.reset(Bench::State::Zero(), p0);
  const auto a = f.update_innovation(nu, m.c, m.r, four);  // R scanned
  const auto b = g.update_innovation(nu, m.c, m.r, four | high);
  EXPECT_EQ(a.status, UpdateStatus::kUpdated);
  EXPECT_EQ(b.dof, a.dof);
  EXPECT_EQ(b.nis, a.nis);
  EXPECT_EQ(f.state(), g.state());
  EXPECT_EQ(f.covariance(), g.covariance());

  const auto c = f.update_joint(nu, m.c, m.r, four);
  const auto d = g.update_joint(nu, m.c, m.r, four | high);
  EXPECT_EQ(d.dof, c.dof);
  EXPECT_EQ(f.state(), g.state());

  const Bench::Covariance post = f.covariance();
  const auto e = f.update_known_posterior(nu, m.c, m.r, four, post);
  const auto h = g.update_known_posterior(nu, m.c, m.r, four | high, post);
  EXPECT_EQ(e.status, UpdateStatus::kUpdated);
  EXPECT_EQ(h.status, e.status);
  EXPECT_EQ(h.dof, e.dof);
  EXPECT_EQ(h.nis, e.nis);
  EXPECT_EQ(f.state(), g.state());
}

}  // namespace
}  // namespace lucid::estimator
