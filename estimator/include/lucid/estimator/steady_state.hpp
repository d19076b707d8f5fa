// SPDX-License-Identifier: MIT
#pragma once
// Steady-state Kalman gain for the cheap embedded path (issue "Estimator" point 4).
//
// solve_dare: the a-priori covariance P of the filter DARE
//   P = A P Aᵀ + Q - A P Cᵀ (C P Cᵀ + R)⁻¹ C P Aᵀ
// by the structure-preserving doubling algorithm (Chu, Fan, Lin 2005) on the dual control
// problem (A -> Aᵀ, B -> Cᵀ): quadratic convergence, no Riccati recursion. Host side, fixed
// size (LU solves, never an explicit inverse).
// SteadyStateFilter: x <- A x + B u, then x <- x + K (z - C x - D u) with the constant gain
// K = P Cᵀ (C P Cᵀ + R)⁻¹ for a fixed set of rows; no covariance on the MCU.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#include <cstdint>

#include "lucid/estimator/kalman_filter.hpp"

namespace lucid::estimator {

enum class DareStatus : uint8_t { kConverged, kNotConverged, kNotPositive };

template <typename Scalar, int NX, int NZ>
struct DareResult {
  DareStatus status = DareStatus::kNotConverged;
  int iterations = 0;
  Eigen::Matrix<Scalar, NX, NX> p;     ///< a-priori steady-state covariance
  Eigen::Matrix<Scalar, NX, NZ> gain;  ///< K = P Cᵀ (C P Cᵀ + R)⁻¹ (zero columns outside the mask)
};

/// Solves the filter DARE for the rows of `mask` (others contribute nothing).
template <typename Scalar, int NX, int NU, int NZ>
[[nodiscard]] DareResult<Scalar, NX, NZ> solve_dare(const LinearModel<Scalar, NX, NU, NZ>& m, uint32_t mask,
                                                    int max_iterations = 60, Scalar tolerance = Scalar(1e-13)) {
  using MatX = Eigen::Matrix<Scalar, NX, NX>;
  DareResult<Scalar, NX, NZ> out;
  Eigen::Matrix<Scalar, NZ, NX> c = m.c;
  Eigen::Matrix<Scalar, NZ, NZ> r = m.r;
  for (int j = 0; j < NZ; ++j) {
    if ((mask >> j) & 1U) continue;
    c.row(j).setZero();
    r.row(j).setZero();
    r.col(j).setZero();
    r(j, j) = Scalar(1);
  }
  const Eigen::LLT<Eigen::Matrix<Scalar, NZ, NZ>> r_llt(r);
  if (r_llt.info() != Eigen::Success) {
    out.status = DareStatus::kNotPositive;
    return out;
  }
  // Dual control form: A_k = Aᵀ, G_0 = Cᵀ R⁻¹ C, H_0 = Q; H_k -> P.
  MatX a = m.a.transpose();
  MatX g = c.transpose() * r_llt.solve(c);
  MatX h = m.q;
  const MatX ident = MatX::Identity();
  for (int k = 0; k < max_iterations; ++k) {
    const Eigen::PartialPivLU<MatX> w(ident + g * h);
    const MatX w_a = w.solve(a);  // (I + G H)⁻¹ A
    const MatX w_g = w.solve(g);  // (I + G H)⁻¹ G
    const MatX h_next = h + a.transpose() * h * w_a;
    const MatX g_next = g + a * w_g * a.transpose();
    a = a * w_a;
    const Scalar change = (h_next - h).norm();
    h = (h_next + h_next.transpose()) * Scalar(0.5);
    g = (g_next + g_next.transpose()) * Scalar(0.5);
    out.iterations = k + 1;
    if (change <= tolerance * (Scalar(1) + h.norm())) {
      out.status = DareStatus::kConverged;
      break;
    }
  }
  out.p = h;
  const Eigen::Matrix<Scalar, NZ, NZ> s = c * h * c.transpose() + r;
  const Eigen::LLT<Eigen::Matrix<Scalar, NZ, NZ>> s_llt(s);
  if (s_llt.info() != Eigen::Success) {
    out.status = DareStatus::kNotPositive;
    return out;
  }
  const Eigen::Matrix<Scalar, NZ, NX> ch = c * h;
  Eigen::Matrix<Scalar, NZ, NX> gain_t;
  for (int i = 0; i < NX; ++i) {
    const Eigen::Matrix<Scalar, NZ, 1> column = ch.col(i);
    gain_t.col(i) = s_llt.solve(column);
  }
  out.gain = gain_t.transpose();
  return out;
}

/// Constant-gain filter: the steady state of KalmanFilter for one fixed set of rows.
template <typename Scalar, int NX, int NU, int NZ>
class SteadyStateFilter {
 public:
  using Model = LinearModel<Scalar, NX, NU, NZ>;
  using State = Eigen::Matrix<Scalar, NX, 1>;

  SteadyStateFilter(const Model& m, const Eigen::Matrix<Scalar, NX, NZ>& gain, uint32_t mask)
      : m_(m), gain_(gain), mask_(mask) {}

  void reset(const State& x0) { x_ = x0; }
  void predict(const Eigen::Matrix<Scalar, NU, 1>& u) { x_ = m_.a * x_ + m_.b * u; }
  void update(const Eigen::Matrix<Scalar, NZ, 1>& z, const Eigen::Matrix<Scalar, NU, 1>& u) {
    Eigen::Matrix<Scalar, NZ, 1> innovation = z - m_.c * x_ - m_.d * u;
    for (int j = 0; j < NZ; ++j) {
      if (((mask_ >> j) & 1U) == 0U) innovation(j) = Scalar(0);
    }
    x_ += gain_ * innovation;
  }
  [[nodiscard]] const State& state() const { return x_; }

 private:
  Model m_;
  Eigen::Matrix<Scalar, NX, NZ> gain_;
  uint32_t mask_;
  State x_ = State::Zero();
};

}  // namespace lucid::estimator
