// SPDX-License-Identifier: MIT
#pragma once
// Linear Kalman filter on fixed-size Eigen: no heap, exceptions, RTTI, I/O or logging, so the
// same source runs on the host (double) and on the Cortex-M4F (float).
//
//   predict:  x <- A x + B u,  P <- A P Aᵀ + Q
//   update:   z = C x + D u + v,  only the rows set in `mask` (multi-rate sensors, faults)
//             S = C P Cᵀ + R,  K = P Cᵀ S⁻¹  (Cholesky of S, one vector right-hand side at a
//             time: Eigen's matrix-RHS triangular solve pulls in malloc)
//             x <- x + K ν,  P <- (I - K C) P (I - K C)ᵀ + K R Kᵀ  (Joseph form), symmetrised
// Rows outside the mask get C row 0, ν 0 and a unit diagonal in S: they contribute nothing.
// For an EKF: predict_linearised() takes the propagated state and the linearised transition, and
// update_innovation() the innovation z - h(x) and the Jacobian H; both share the code above.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cstdint>

namespace lucid::estimator {

/// Constant model of a discrete linear system (what the MCU stores).
template <typename Scalar, int NX, int NU, int NZ>
struct LinearModel {
  using StateMatrix = Eigen::Matrix<Scalar, NX, NX>;
  Eigen::Matrix<Scalar, NX, NX> a = StateMatrix::Identity();
  Eigen::Matrix<Scalar, NX, NU> b = Eigen::Matrix<Scalar, NX, NU>::Zero();
  Eigen::Matrix<Scalar, NZ, NX> c = Eigen::Matrix<Scalar, NZ, NX>::Zero();
  Eigen::Matrix<Scalar, NZ, NU> d = Eigen::Matrix<Scalar, NZ, NU>::Zero();
  Eigen::Matrix<Scalar, NX, NX> q = StateMatrix::Zero();
  Eigen::Matrix<Scalar, NZ, NZ> r = Eigen::Matrix<Scalar, NZ, NZ>::Identity();
};

enum class UpdateStatus : uint8_t {
  kUpdated,        ///< at least one row used
  kNoMeasurement,  ///< mask empty: nothing to do
  kGated,          ///< NIS above the gate: state and covariance unchanged
  kNotPositive,    ///< S not positive definite (numerical failure): unchanged
};

/// `CompactRows` > 0: an update with exactly that many used rows solves only those, at
/// compile-time size (mathematically the full masked problem; the last bits may round
/// differently). The bench filter's usual tick has 4 of its 7 rows (no IMU sample): its M4 step
/// went from 2063 to 1217 instructions. One size only: an instantiation per row count would
/// add minutes of compile time.
template <typename Scalar, int NX, int NU, int NZ, int CompactRows = 0>
class KalmanFilter {
 public:
  using Model = LinearModel<Scalar, NX, NU, NZ>;
  using State = Eigen::Matrix<Scalar, NX, 1>;
  using Covariance = Eigen::Matrix<Scalar, NX, NX>;
  using Input = Eigen::Matrix<Scalar, NU, 1>;
  using Measurement = Eigen::Matrix<Scalar, NZ, 1>;
  using Mask = uint32_t;  ///< bit j: row j of z is used
  static_assert(NZ <= 32, "mask has 32 bits");

  struct UpdateResult {
    UpdateStatus status = UpdateStatus::kNoMeasurement;
    Scalar nis = Scalar(0);  ///< νᵀ S⁻¹ ν over the used rows
    int dof = 0;             ///< number of used rows
  };

  void reset(const State& x0, const Covariance& p0) {
    x_ = x0;
    p_ = p0;
  }

  void predict(const Model& m, const Input& u) {
    x_ = m.a * x_ + m.b * u;
    p_ = m.a * p_ * m.a.transpose() + m.q;
    p_ = (p_ + p_.transpose()) * Scalar(0.5);
  }

  /// EKF prediction: the caller propagated the state (`x_next`) and linearised the transition
  /// (`phi`, discrete process noise `qd`).
  void predict_linearised(const State& x_next, const Covariance& phi, const Covariance& qd) {
    x_ = x_next;
    p_ = phi * p_ * phi.transpose() + qd;
    p_ = (p_ + p_.transpose()) * Scalar(0.5);
  }

  /// Updates with the rows of `z` selected by `mask`. `nis_gate` <= 0 disables gating.
  [[nodiscard]] UpdateResult update(const Model& m, const Measurement& z, const Input& u, Mask mask,
                                    Scalar nis_gate = Scalar(0)) {
    return update_innovation(z - m.c * x_ - m.d * u, m.c, m.r, mask, nis_gate);
  }

  /// Update from an innovation ν = z - h(x) with Jacobian `h` (= C for a linear model).
  [[nodiscard]] UpdateResult update_innovation(const Measurement& nu, const Eigen::Matrix<Scalar, NZ, NX>& h,
                                               const Eigen::Matrix<Scalar, NZ, NZ>& r_full, Mask mask,
                                               Scalar nis_gate = Scalar(0)) {
    if constexpr (CompactRows > 0) {
      int rows[NZ] = {};
      int m = 0;
      for (int j = 0; j < NZ; ++j) {
        if ((mask >> j) & 1U) rows[m++] = j;
      }
      if (m == CompactRows) return update_rows<CompactRows>(rows, nu, h, r_full, nis_gate);
    }
    return update_full(nu, h, r_full, mask, nis_gate);
  }

  [[nodiscard]] const State& state() const { return x_; }
  [[nodiscard]] const Covariance& covariance() const { return p_; }
  /// Gain of the last successful update (rows outside that update's mask are zero).
  [[nodiscard]] const Eigen::Matrix<Scalar, NX, NZ>& last_gain() const { return gain_; }
  /// True when x and P are finite and P's diagonal is non-negative and below `max_variance`.
  [[nodiscard]] bool healthy(Scalar max_variance) const {
    if (!x_.allFinite() || !p_.allFinite()) return false;
    for (int i = 0; i < NX; ++i) {
      if (p_(i, i) < Scalar(0) || p_(i, i) > max_variance) return false;
    }
    return true;
  }

 private:
  /// The full NZ-row problem: unused rows get a zero C row, a zero innovation and unit variance.
  UpdateResult update_full(const Measurement& nu, const Eigen::Matrix<Scalar, NZ, NX>& h,
                           const Eigen::Matrix<Scalar, NZ, NZ>& r_full, Mask mask, Scalar nis_gate) {
    UpdateResult result;
    Eigen::Matrix<Scalar, NZ, NX> c = h;
    Eigen::Matrix<Scalar, NZ, NZ> r = r_full;
    Measurement innovation = nu;
    for (int j = 0; j < NZ; ++j) {
      if ((mask >> j) & 1U) {
        ++result.dof;
        continue;
      }
      c.row(j).setZero();
      r.row(j).setZero();
      r.col(j).setZero();
      r(j, j) = Scalar(1);
      innovation(j) = Scalar(0);
    }
    if (result.dof == 0) return result;

    const Eigen::Matrix<Scalar, NZ, NX> cp = c * p_;
    Eigen::Matrix<Scalar, NZ, NZ> s = cp * c.transpose() + r;
    s = (s + s.transpose()) * Scalar(0.5);
    const Eigen::LLT<Eigen::Matrix<Scalar, NZ, NZ>> llt(s);
    if (llt.info() != Eigen::Success) {
      result.status = UpdateStatus::kNotPositive;
      return result;
    }
    const Measurement s_inv_nu = llt.solve(innovation);
    result.nis = innovation.dot(s_inv_nu);
    if (nis_gate > Scalar(0) && result.nis > nis_gate) {
      result.status = UpdateStatus::kGated;
      return result;
    }
    // Kᵀ = S⁻¹ C P, one column of C P at a time.
    Eigen::Matrix<Scalar, NZ, NX> gain_t;
    for (int i = 0; i < NX; ++i) {
      const Measurement column = cp.col(i);
      gain_t.col(i) = llt.solve(column);
    }
    const Eigen::Matrix<Scalar, NX, NZ> gain = gain_t.transpose();
    x_ += gain * innovation;
    const Covariance i_kc = Covariance::Identity() - gain * c;
    p_ = i_kc * p_ * i_kc.transpose() + gain * r * gain.transpose();
    p_ = (p_ + p_.transpose()) * Scalar(0.5);
    gain_ = gain;
    result.status = UpdateStatus::kUpdated;
    return result;
  }

  template <int M>
  UpdateResult update_rows(const int* rows, const Measurement& nu, const Eigen::Matrix<Scalar, NZ, NX>& h,
                           const Eigen::Matrix<Scalar, NZ, NZ>& r_full, Scalar nis_gate) {
    UpdateResult result;
    result.dof = M;
    Eigen::Matrix<Scalar, M, NX> c;
    Eigen::Matrix<Scalar, M, M> r;
    Eigen::Matrix<Scalar, M, 1> innovation;
    for (int a = 0; a < M; ++a) {
      c.row(a) = h.row(rows[a]);
      innovation(a) = nu(rows[a]);
      for (int b = 0; b < M; ++b) r(a, b) = r_full(rows[a], rows[b]);
    }
    const Eigen::Matrix<Scalar, M, NX> cp = c * p_;
    Eigen::Matrix<Scalar, M, M> s = cp * c.transpose() + r;
    s = (s + s.transpose()) * Scalar(0.5);
    const Eigen::LLT<Eigen::Matrix<Scalar, M, M>> llt(s);
    if (llt.info() != Eigen::Success) {
      result.status = UpdateStatus::kNotPositive;
      return result;
    }
    const Eigen::Matrix<Scalar, M, 1> s_inv_nu = llt.solve(innovation);
    result.nis = innovation.dot(s_inv_nu);
    if (nis_gate > Scalar(0) && result.nis > nis_gate) {
      result.status = UpdateStatus::kGated;
      return result;
    }
    // Kᵀ = S⁻¹ C P, one column of C P at a time.
    Eigen::Matrix<Scalar, M, NX> gain_t;
    for (int i = 0; i < NX; ++i) {
      const Eigen::Matrix<Scalar, M, 1> column = cp.col(i);
      gain_t.col(i) = llt.solve(column);
    }
    const Eigen::Matrix<Scalar, NX, M> gain = gain_t.transpose();
    x_ += gain * innovation;
    const Covariance i_kc = Covariance::Identity() - gain * c;
    p_ = i_kc * p_ * i_kc.transpose() + gain * r * gain.transpose();
    p_ = (p_ + p_.transpose()) * Scalar(0.5);
    gain_.setZero();
    for (int a = 0; a < M; ++a) gain_.col(rows[a]) = gain.col(a);
    result.status = UpdateStatus::kUpdated;
    return result;
  }

  State x_ = State::Zero();
  Covariance p_ = Covariance::Identity();
  Eigen::Matrix<Scalar, NX, NZ> gain_ = Eigen::Matrix<Scalar, NX, NZ>::Zero();
};

}  // namespace lucid::estimator
