// SPDX-License-Identifier: MIT
#pragma once
// Linear Kalman filter on fixed-size Eigen: no heap, exceptions, RTTI, I/O or logging, so the
// same source runs on the host (double) and on the Cortex-M4F (float).
//
//   predict:  x <- A x + B u,  P <- A P Aᵀ + Q
//   update:   z = C x + D u + v,  only the rows set in `mask` (multi-rate sensors, faults)
//             uncorrelated rows (R diagonal over them, the usual case): one row at a time, as
//             PX4-ECL fuses, with each row's innovation taken after the rows before it; for
//             each row c, r:  s = c P cᵀ + r,  k = P cᵀ / s,  x <- x + k ν,
//             P <- (I - k c) P (I - k c)ᵀ + k r kᵀ  (Joseph form, as two rank-1 corrections
//             on P's upper triangle, mirrored; P cᵀ over c's nonzero columns only)
//             correlated rows: the joint problem, S = C P Cᵀ + R, K = P Cᵀ S⁻¹ by Cholesky
//             (one vector right-hand side at a time: Eigen's matrix-RHS solve pulls in malloc)
//             Both are the same update in exact arithmetic (NIS and gate included: the NIS
//             of the joint innovation is the sum of the row-wise ones), and both commit
//             nothing when the NIS is above the gate or a variance (a row's s, a Cholesky
//             pivot's square) is below the smallest normal number: not positive, NaN, or so
//             small that its reciprocal overflows.
// For an EKF: predict_linearised() takes the propagated state and the linearised transition, and
// update_innovation() the innovation z - h(x) and the Jacobian H; both share the code above.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

namespace lucid::estimator {

namespace detail {
template <class F, int... I>
constexpr void unroll_each(F& f, std::integer_sequence<int, I...>) {
  (f(std::integral_constant<int, I>{}), ...);
}
/// f(i) for i = 0 .. N-1 as compile-time constants: the small fixed-size loops below unrolled
/// on every compiler and optimisation level (GCC at -O2 keeps a triangular loop nest rolled).
template <int N, class F>
constexpr void unroll(F&& f) {
  unroll_each(f, std::make_integer_sequence<int, N>{});
}
}  // namespace detail

/// Which measurement rows have correlated noise, worked out from R once, when the filter is set
/// up (R is known then), so an update need not scan R: on the board that scan cost ~175 of the
/// 784 instructions of an estimator step.
template <int NZ>
struct RowCorrelation {
  uint32_t with[NZ] = {};  ///< bit k of with[j]: R(j, k) or R(k, j) is nonzero (k != j)
  uint32_t any = 0;        ///< the rows correlated with at least one other row
  bool known = false;      ///< false: not indexed (update() scans R, as for an EKF's R)

  /// True when no two rows of `mask` have correlated noise (one AND in the usual diagonal case).
  [[nodiscard]] bool uncorrelated(uint32_t mask) const {
    for (uint32_t rest = mask & any; rest != 0U; rest &= rest - 1U) {
      if ((with[__builtin_ctz(rest)] & mask) != 0U) return false;
    }
    return true;
  }
};

/// R's correlation structure (every model factory calls this after setting R).
template <typename Scalar, int NZ>
[[nodiscard]] RowCorrelation<NZ> index_rows(const Eigen::Matrix<Scalar, NZ, NZ>& r) {
  static_assert(NZ <= 32, "mask has 32 bits");
  RowCorrelation<NZ> out;
  for (int j = 0; j < NZ; ++j) {
    for (int k = 0; k < NZ; ++k) {
      if (k != j && (r(j, k) != Scalar(0) || r(k, j) != Scalar(0))) out.with[j] |= 1U << static_cast<unsigned>(k);
    }
    if (out.with[j] != 0U) out.any |= 1U << static_cast<unsigned>(j);
  }
  out.known = true;
  return out;
}

/// Constant model of a discrete linear system (what the MCU stores). A factory that sets R
/// also sets `rows = index_rows(r)`; whoever changes R afterwards must index again (a model
/// left unindexed is still right: update() then scans R every call).
template <typename Scalar, int NX, int NU, int NZ>
struct LinearModel {
  using StateMatrix = Eigen::Matrix<Scalar, NX, NX>;
  Eigen::Matrix<Scalar, NX, NX> a = StateMatrix::Identity();
  Eigen::Matrix<Scalar, NX, NU> b = Eigen::Matrix<Scalar, NX, NU>::Zero();
  Eigen::Matrix<Scalar, NZ, NX> c = Eigen::Matrix<Scalar, NZ, NX>::Zero();
  Eigen::Matrix<Scalar, NZ, NU> d = Eigen::Matrix<Scalar, NZ, NU>::Zero();
  Eigen::Matrix<Scalar, NX, NX> q = StateMatrix::Zero();
  Eigen::Matrix<Scalar, NZ, NZ> r = Eigen::Matrix<Scalar, NZ, NZ>::Identity();
  RowCorrelation<NZ> rows{};  ///< R's correlation structure (index_rows(r)), or not known
};

/// `m` in another scalar type (the board builds its models in double and steps them in float),
/// its R indexed again: a tiny covariance may round to 0 in float.
template <typename To, typename From, int NX, int NU, int NZ>
[[nodiscard]] LinearModel<To, NX, NU, NZ> cast_model(const LinearModel<From, NX, NU, NZ>& m) {
  LinearModel<To, NX, NU, NZ> out;
  out.a = m.a.template cast<To>();
  out.b = m.b.template cast<To>();
  out.c = m.c.template cast<To>();
  out.d = m.d.template cast<To>();
  out.q = m.q.template cast<To>();
  out.r = m.r.template cast<To>();
  out.rows = index_rows(out.r);
  return out;
}

enum class UpdateStatus : uint8_t {
  kUpdated,        ///< at least one row used
  kNoMeasurement,  ///< mask empty: nothing to do
  kGated,          ///< NIS above the gate: state and covariance unchanged
  kNotPositive,    ///< S not positive definite, or a variance subnormal (numerical failure): unchanged
};

template <typename Scalar, int NX, int NU, int NZ>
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

  /// Starts from x0 and P0's symmetric part (every later step keeps P exactly symmetric, and
  /// propagate() relies on it). A symmetric P0 is taken bit for bit.
  void reset(const State& x0, const Covariance& p0) {
    x_ = x0;
    p_ = (p0 + p0.transpose()) * Scalar(0.5);  // as covariance() itself: symmetric, so no aliasing harm
  }

  void predict(const Model& m, const Input& u) {
    x_ = m.a * x_ + m.b * u;
    propagate(m.a, m.q);
  }

  /// The two halves of predict(), for a filter that takes its covariance from a
  /// CovarianceSchedule: the state alone, and the covariance alone (when the known one does not
  /// apply after all, e.g. a gated sample).
  void predict_state(const Model& m, const Input& u) { x_ = m.a * x_ + m.b * u; }
  void predict_covariance(const Model& m) { propagate(m.a, m.q); }

  /// The update of update_innovation() when the posterior covariance is already known
  /// (CovarianceSchedule), for rows whose noise is uncorrelated (R diagonal over `mask`):
  ///   w = Hᵀ R⁻¹ ν,  Δx = P⁺ w,  NIS = νᵀ R⁻¹ ν − wᵀ P⁺ w,
  /// the same Δx and NIS as the full update in exact arithmetic. Commits x and P = `p_post` when
  /// the NIS passes the gate (with no rows: P = `p_post`, which is then the prior); gated or a
  /// row variance below the smallest normal number (zero, negative, NaN, subnormal: its
  /// reciprocal may overflow): nothing changes. `p_post` must be symmetric (a schedule's is).
  /// Mask bits past the last row select nothing.
  [[nodiscard]] UpdateResult update_known_posterior(const Measurement& nu, const Eigen::Matrix<Scalar, NZ, NX>& h,
                                                    const Eigen::Matrix<Scalar, NZ, NZ>& r, Mask mask,
                                                    const Covariance& p_post, Scalar nis_gate = Scalar(0)) {
    UpdateResult result;
    State w = State::Zero();
    Scalar weighted = Scalar(0);
    for (Mask rest = mask & kAllRows; rest != 0U; rest &= rest - 1U) {
      const int j = __builtin_ctz(rest);
      if (!(r(j, j) >= kSmallestNormal)) {  // NaN too
        result.status = UpdateStatus::kNotPositive;
        return result;
      }
      ++result.dof;
      const Scalar scaled = nu(j) / r(j, j);
      weighted += scaled * nu(j);
      w.noalias() += scaled * h.row(j).transpose();
    }
    if (result.dof == 0) {
      p_ = p_post;
      return result;
    }
    const State dx = p_post * w;
    result.nis = weighted - w.dot(dx);
    if (nis_gate > Scalar(0) && result.nis > nis_gate) {
      result.status = UpdateStatus::kGated;
      return result;
    }
    x_ += dx;
    p_ = p_post;
    result.status = UpdateStatus::kUpdated;
    return result;
  }

  /// EKF prediction: the caller propagated the state (`x_next`) and linearised the transition
  /// (`phi`, discrete process noise `qd`).
  void predict_linearised(const State& x_next, const Covariance& phi, const Covariance& qd) {
    x_ = x_next;
    propagate(phi, qd);
  }

  /// Updates with the rows of `z` selected by `mask` (bits past the last row select nothing).
  /// `nis_gate` <= 0 disables gating.
  [[nodiscard]] UpdateResult update(const Model& m, const Measurement& z, const Input& u, Mask mask,
                                    Scalar nis_gate = Scalar(0)) {
    return update_innovation(z - m.c * x_ - m.d * u, m.c, m.r, m.rows, mask, nis_gate);
  }

  /// Update from an innovation ν = z - h(x) with Jacobian `h` (= C for a linear model).
  [[nodiscard]] UpdateResult update_innovation(const Measurement& nu, const Eigen::Matrix<Scalar, NZ, NX>& h,
                                               const Eigen::Matrix<Scalar, NZ, NZ>& r, Mask mask,
                                               Scalar nis_gate = Scalar(0)) {
    return update_rows(uncorrelated(r, mask), nu, h, r, mask, nis_gate);
  }

  /// The same with R's correlation structure known from set-up (`rows`: index_rows(r)); an
  /// unknown one (rows.known false) is worked out from R here.
  [[nodiscard]] UpdateResult update_innovation(const Measurement& nu, const Eigen::Matrix<Scalar, NZ, NX>& h,
                                               const Eigen::Matrix<Scalar, NZ, NZ>& r, const RowCorrelation<NZ>& rows,
                                               Mask mask, Scalar nis_gate = Scalar(0)) {
    return update_rows(rows.known ? rows.uncorrelated(mask) : uncorrelated(r, mask), nu, h, r, mask, nis_gate);
  }

  /// The joint solve of the used rows, whatever R is (update_innovation() uses it for
  /// correlated rows only: it costs several times the row-wise update).
  [[nodiscard]] UpdateResult update_joint(const Measurement& nu, const Eigen::Matrix<Scalar, NZ, NX>& h,
                                          const Eigen::Matrix<Scalar, NZ, NZ>& r_full, Mask mask,
                                          Scalar nis_gate = Scalar(0)) {
    // Unused rows get a zero C row, a zero innovation and unit variance: they add nothing.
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
    // LLT takes any positive pivot; one whose square is subnormal makes the solves overflow.
    for (int j = 0; j < NZ; ++j) {
      const Scalar pivot = llt.matrixLLT()(j, j);
      if (!(pivot * pivot >= kSmallestNormal)) {
        result.status = UpdateStatus::kNotPositive;
        return result;
      }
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
    result.status = UpdateStatus::kUpdated;
    return result;
  }

  [[nodiscard]] const State& state() const { return x_; }
  [[nodiscard]] const Covariance& covariance() const { return p_; }
  /// True when x and P are finite and P's diagonal is non-negative and below `max_variance`.
  [[nodiscard]] bool healthy(Scalar max_variance) const {
    if (!x_.allFinite() || !p_.allFinite()) return false;
    for (int i = 0; i < NX; ++i) {
      if (p_(i, i) < Scalar(0) || p_(i, i) > max_variance) return false;
    }
    return true;
  }

 private:
  /// True when no two used rows have correlated noise, from R itself (an EKF's R, or a model not
  /// indexed): it visits only the used pairs, 6 for the bench filter's usual 4 rows.
  static bool uncorrelated(const Eigen::Matrix<Scalar, NZ, NZ>& r, Mask mask) {
    for (Mask rest = mask & kAllRows; rest != 0U; rest &= rest - 1U) {
      const int a = __builtin_ctz(rest);
      for (Mask later = rest & (rest - 1U); later != 0U; later &= later - 1U) {
        const int b = __builtin_ctz(later);
        if (r(a, b) != Scalar(0) || r(b, a) != Scalar(0)) return false;
      }
    }
    return true;
  }

  /// Row-wise or joint (one call site of each, so the compiler inlines them as before).
  UpdateResult update_rows(bool rowwise, const Measurement& nu, const Eigen::Matrix<Scalar, NZ, NX>& h,
                           const Eigen::Matrix<Scalar, NZ, NZ>& r, Mask mask, Scalar nis_gate) {
    if (rowwise) return update_sequential(nu, h, r, mask & kAllRows, nis_gate);
    return update_joint(nu, h, r, mask & kAllRows, nis_gate);
  }

  /// P <- A P Aᵀ + Q, symmetric by construction: A P once (NX³ products), then the upper
  /// triangle of (A P) Aᵀ (NX²(NX+1)/2), mirrored, with Q's symmetric part. For the symmetric P
  /// this class keeps (reset() symmetrises P0, every step mirrors), the same matrix as the full
  /// product averaged with its transpose, with 4/5 of its products for NX = 5.
  void propagate(const Covariance& a, const Covariance& q) {
    const Covariance ap = a * p_;
    detail::unroll<NX * NX>([&](auto index) {
      constexpr int kRow = decltype(index)::value % NX;
      constexpr int kCol = decltype(index)::value / NX;
      if constexpr (kRow <= kCol) {
        Scalar sum = Scalar(0);
        detail::unroll<NX>([&](auto i) {
          constexpr int kI = decltype(i)::value;
          sum += ap(kRow, kI) * a(kCol, kI);
        });
        const Scalar value = sum + (q(kRow, kCol) + q(kCol, kRow)) * Scalar(0.5);
        p_(kRow, kCol) = value;
        p_(kCol, kRow) = value;
      }
    });
  }

  /// One used row at a time (`mask` within kAllRows), on a copy that is committed only when the whole update passes.
  /// Only a row's nonzero columns are visited: most rows of a mechanical model measure one
  /// state (a position, a velocity), for which P cᵀ is a column of P. P stays symmetric: each
  /// row's correction is computed on the upper triangle and mirrored.
  UpdateResult update_sequential(const Measurement& nu, const Eigen::Matrix<Scalar, NZ, NX>& h,
                                 const Eigen::Matrix<Scalar, NZ, NZ>& r, Mask mask, Scalar nis_gate) {
    UpdateResult result;
    State x = x_;
    Covariance p = p_;
    for (Mask rest = mask; rest != 0U; rest &= rest - 1U) {
      const int j = __builtin_ctz(rest);
      ++result.dof;
      // P cᵀ and c (x - x_prior) over c's nonzero columns (a NaN in c counts as nonzero).
      State pc = State::Zero();
      Scalar c_dx = Scalar(0);
      for (int i = 0; i < NX; ++i) {
        const Scalar ci = h(j, i);
        if (ci == Scalar(0)) continue;
        pc.noalias() += ci * p.col(i);
        c_dx += ci * (x(i) - x_(i));
      }
      Scalar cpc = Scalar(0);
      for (int i = 0; i < NX; ++i) {
        if (h(j, i) != Scalar(0)) cpc += h(j, i) * pc(i);
      }
      const Scalar s = cpc + r(j, j);
      // NaN too; a subnormal s would make 1/s overflow to Inf.
      if (!(s >= kSmallestNormal)) {
        result.status = UpdateStatus::kNotPositive;
        return result;
      }
      // This row's innovation given the rows before it: ν_j - c (x - x_prior).
      const Scalar innovation = nu(j) - c_dx;
      const Scalar inverse_s = Scalar(1) / s;  // one division a row (14 cycles each on the M4F)
      result.nis += innovation * innovation * inverse_s;
      const State k = pc * inverse_s;
      x += k * innovation;
      // (I - k c) P (I - k c)ᵀ + r k kᵀ = M - (M cᵀ) kᵀ + r k kᵀ with M = P - k (P cᵀ)ᵀ and
      // M cᵀ = P cᵀ - k c P cᵀ: P - k (P cᵀ)ᵀ - v kᵀ with v = M cᵀ - r k (for any k; with the
      // optimal one v is only rounding, which this form keeps from making P indefinite).
      const State v = (pc - k * cpc) - r(j, j) * k;
      detail::unroll<NX * NX>([&](auto index) {
        constexpr int kRow = decltype(index)::value % NX;
        constexpr int kCol = decltype(index)::value / NX;
        if constexpr (kRow <= kCol) {
          const Scalar value = p(kRow, kCol) - k(kRow) * pc(kCol) - v(kRow) * k(kCol);
          p(kRow, kCol) = value;
          p(kCol, kRow) = value;
        }
      });
    }
    if (result.dof == 0) return result;
    if (nis_gate > Scalar(0) && result.nis > nis_gate) {
      result.status = UpdateStatus::kGated;
      return result;
    }
    x_ = x;
    p_ = p;
    result.status = UpdateStatus::kUpdated;
    return result;
  }

  /// Every measurement row's bit.
  static constexpr Mask kAllRows = NZ == 32 ? ~Mask(0) : (Mask(1) << static_cast<unsigned>(NZ)) - 1U;
  /// The smallest variance an update divides by: below it (subnormal) the reciprocal overflows.
  static constexpr Scalar kSmallestNormal = std::numeric_limits<Scalar>::min();

  State x_ = State::Zero();
  Covariance p_ = Covariance::Identity();
};

}  // namespace lucid::estimator
