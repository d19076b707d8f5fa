// SPDX-License-Identifier: MIT
// expm, ZOH and Van Loan against analytic results and an independent Taylor series /
// quadrature.
#include "lucid/estimator/discretize.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "lucid/estimator/bench_model.hpp"

namespace lucid::estimator {
namespace {

template <int N>
Eigen::Matrix<double, N, N> taylor_expm(const Eigen::Matrix<double, N, N>& m) {
  // Independent reference: scaling by 2^-s, 30-term Taylor series, squaring.
  int s = 0;
  const double norm = m.cwiseAbs().rowwise().sum().maxCoeff();
  while (norm / std::ldexp(1.0, s) > 0.1) ++s;
  const Eigen::Matrix<double, N, N> a = m / std::ldexp(1.0, s);
  Eigen::Matrix<double, N, N> term = Eigen::Matrix<double, N, N>::Identity();
  Eigen::Matrix<double, N, N> sum = term;
  for (int k = 1; k < 30; ++k) {
    term = term * a / k;
    sum += term;
  }
  for (int i = 0; i < s; ++i) sum = sum * sum;
  return sum;
}

TEST(Expm, RotationIsAnalytic) {
  const double w = 3.0, t = 1.7;
  Eigen::Matrix2d m;
  m << 0, w * t, -w * t, 0;
  Eigen::Matrix2d expected;
  expected << std::cos(w * t), std::sin(w * t), -std::sin(w * t), std::cos(w * t);
  EXPECT_LT((expm<double, 2>(m) - expected).norm(), 1e-13);
}

TEST(Expm, MatchesTaylorSeriesForLargeAndSmallNorms) {
  Eigen::Matrix<double, 5, 5> m;
  m << -1.0, 2.0, 0.5, 0.0, 3.0,  //
      0.1, -4.0, 1.0, 2.0, 0.0,   //
      0.0, 0.3, -0.2, 7.0, 1.0,   //
      2.0, 0.0, -3.0, -1.0, 0.5,  //
      0.2, 0.1, 0.0, 0.4, -2.0;
  for (const double scale : {1e-4, 1e-2, 1.0, 5.0}) {
    const Eigen::Matrix<double, 5, 5> a = m * scale;
    const auto mine = expm<double, 5>(a);
    const auto ref = taylor_expm<5>(a);
    EXPECT_LT((mine - ref).norm() / ref.norm(), 1e-12) << "scale " << scale;
  }
}

TEST(Discretize, DoubleIntegratorIsAnalytic) {
  // x = [p, v], u = a, white acceleration noise of density q.
  const double dt = 0.01, q = 0.7;
  Eigen::Matrix2d a;
  a << 0, 1, 0, 0;
  Eigen::Vector2d b(0, 1);
  Eigen::Matrix2d qc = Eigen::Matrix2d::Zero();
  qc(1, 1) = q;
  const auto d = discretize<double, 2, 1>(a, b, qc, dt);
  Eigen::Matrix2d ad;
  ad << 1, dt, 0, 1;
  Eigen::Vector2d bd(dt * dt / 2, dt);
  Eigen::Matrix2d qd;
  qd << dt * dt * dt / 3, dt * dt / 2, dt * dt / 2, dt;
  qd *= q;
  EXPECT_LT((d.a - ad).norm(), 1e-15);
  EXPECT_LT((d.b - bd).norm(), 1e-15);
  EXPECT_LT((d.q - qd).norm() / qd.norm(), 1e-12);
}

TEST(Discretize, BenchModelMatchesQuadrature) {
  // Ad = e^{A dt}; Bd = ∫0^dt e^{As} ds B; Qd = ∫0^dt e^{As} Qc e^{Aᵀs} ds by Simpson's rule
  // on the Taylor-series exponential: independent of the Padé/Van Loan code path.
  const bench::Physical<double> p{16.0, 8.9, 10000.0, 175.0, 3.0};
  const bench::Noise<double> n{1e-6, 1e-3, 0.05, 0.5, 50.0, 0.02};
  const auto cm = bench::continuous(p, n);
  const double dt = 2e-4;
  const auto d = discretize<double, 5, 1>(cm.a, cm.b, cm.q, dt);
  EXPECT_LT((d.a - taylor_expm<5>(cm.a * dt)).norm(), 1e-13);
  constexpr int kSteps = 200;
  Eigen::Matrix<double, 5, 1> bd = Eigen::Matrix<double, 5, 1>::Zero();
  Eigen::Matrix<double, 5, 5> qd = Eigen::Matrix<double, 5, 5>::Zero();
  for (int i = 0; i <= kSteps; ++i) {
    const double s = dt * i / kSteps;
    const double w = (i == 0 || i == kSteps) ? 1.0 : (i % 2 ? 4.0 : 2.0);
    const auto e = taylor_expm<5>(cm.a * s);
    bd += w * e * cm.b;
    qd += w * e * cm.q * e.transpose();
  }
  bd *= dt / (3.0 * kSteps);
  qd *= dt / (3.0 * kSteps);
  EXPECT_LT((d.b - bd).norm() / bd.norm(), 1e-10);
  EXPECT_LT((d.q - qd).norm() / qd.norm(), 1e-10);
  // Qd is symmetric positive semi-definite.
  EXPECT_LT((d.q - d.q.transpose()).norm(), 1e-20);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>> eig(d.q);
  EXPECT_GT(eig.eigenvalues().minCoeff(), -1e-18);
}

TEST(Discretize, ThesisEquation229IsNotTheExactDiscretisation) {
  // The thesis's discrete A (eq. 2.29) has a zero in A(2,2); the exact one is close to I.
  const bench::Physical<double> p{16.0, 8.9, 10000.0, 0.0, 0.0};
  const bench::Noise<double> n{1e-6, 1e-3, 0.05, 0.5, 50.0, 0.02};
  const auto d = bench::discrete<double>(p, n, 2e-4);
  EXPECT_NEAR(d.a(bench::kXh, bench::kXh), 1.0, 1e-2);
  EXPECT_NEAR(d.a(bench::kXdR, bench::kXdR), 1.0, 1e-2);
}

}  // namespace
}  // namespace lucid::estimator
