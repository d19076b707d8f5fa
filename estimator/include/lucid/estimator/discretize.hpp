// SPDX-License-Identifier: MIT
#pragma once
// Exact discretisation of continuous linear models (host side; the MCU receives the result).
//   expm:         matrix exponential, Padé(13) scaling and squaring (Higham 2005, Alg. 2.3)
//   zoh:          x' = A x + B u with u held over dt  ->  Ad = e^{A dt}, Bd = ∫ e^{A s} ds B
//   van_loan:     white process noise of spectral density Qc -> Qd = ∫ e^{A s} Qc e^{Aᵀ s} ds
// Fixed-size Eigen only: no heap. Header-only. The board discretises a CONFIG itself
// (firmware), so nothing here may reach Eigen's blocked kernels (GEMM above 8x8, the blocked LU
// and matrix-RHS triangular solves), which reference the heap even at fixed size: products are
// coefficient-based (lazyProduct) and the Padé solve is solve_square below.

#include <Eigen/Core>
#include <cmath>

namespace lucid::estimator {

/// X with A X = B, for fixed-size A: Gaussian elimination with partial pivoting, in place on
/// copies. (A singular A gives non-finite X.)
template <typename Scalar, int N, int M>
[[nodiscard]] Eigen::Matrix<Scalar, N, M> solve_square(Eigen::Matrix<Scalar, N, N> a, Eigen::Matrix<Scalar, N, M> b) {
  for (int k = 0; k < N; ++k) {
    int pivot_row = k;
    for (int i = k + 1; i < N; ++i) {
      if (std::abs(a(i, k)) > std::abs(a(pivot_row, k))) pivot_row = i;
    }
    if (pivot_row != k) {
      a.row(k).swap(a.row(pivot_row));
      b.row(k).swap(b.row(pivot_row));
    }
    for (int i = k + 1; i < N; ++i) {
      const Scalar f = a(i, k) / a(k, k);
      for (int j = k; j < N; ++j) a(i, j) -= f * a(k, j);
      for (int j = 0; j < M; ++j) b(i, j) -= f * b(k, j);
    }
  }
  for (int k = N - 1; k >= 0; --k) {
    for (int j = 0; j < M; ++j) {
      Scalar sum = b(k, j);
      for (int i = k + 1; i < N; ++i) sum -= a(k, i) * b(i, j);
      b(k, j) = sum / a(k, k);
    }
  }
  return b;
}

/// e^{M} for a fixed-size square matrix.
template <typename Scalar, int N>
[[nodiscard]] Eigen::Matrix<Scalar, N, N> expm(const Eigen::Matrix<Scalar, N, N>& m) {
  using Mat = Eigen::Matrix<Scalar, N, N>;
  // Padé(13) coefficients b_0..b_13 (Higham 2005, Table 2.3 and eq. 2.1).
  constexpr double kPade13[] = {64764752532480000.0,
                                32382376266240000.0,
                                7771770303897600.0,
                                1187353796428800.0,
                                129060195264000.0,
                                10559470521600.0,
                                670442572800.0,
                                33522128640.0,
                                1323241920.0,
                                40840800.0,
                                960960.0,
                                16380.0,
                                182.0,
                                1.0};
  constexpr double kTheta13 = 5.371920351148152;
  const double norm1 = static_cast<double>(m.cwiseAbs().colwise().sum().maxCoeff());
  int squarings = 0;
  if (norm1 > kTheta13) squarings = static_cast<int>(std::ceil(std::log2(norm1 / kTheta13)));
  const Mat a = m / static_cast<Scalar>(std::ldexp(1.0, squarings));
  const Mat ident = Mat::Identity();
  const Mat a2 = a.lazyProduct(a);
  const Mat a4 = a2.lazyProduct(a2);
  const Mat a6 = a4.lazyProduct(a2);
  const auto c = [&](int i) { return static_cast<Scalar>(kPade13[i]); };
  const Mat u_high = c(13) * a6 + c(11) * a4 + c(9) * a2;
  const Mat u_inner = a6.lazyProduct(u_high) + c(7) * a6 + c(5) * a4 + c(3) * a2 + c(1) * ident;
  const Mat u = a.lazyProduct(u_inner);
  const Mat v_high = c(12) * a6 + c(10) * a4 + c(8) * a2;
  const Mat v = a6.lazyProduct(v_high) + c(6) * a6 + c(4) * a4 + c(2) * a2 + c(0) * ident;
  Mat result = solve_square<Scalar, N, N>(v - u, v + u);
  for (int i = 0; i < squarings; ++i) {
    const Mat squared = result.lazyProduct(result);
    result = squared;
  }
  return result;
}

template <typename Scalar, int NX, int NU>
struct DiscreteSystem {
  Eigen::Matrix<Scalar, NX, NX> a;  ///< Ad
  Eigen::Matrix<Scalar, NX, NU> b;  ///< Bd (zero-order hold)
  Eigen::Matrix<Scalar, NX, NX> q;  ///< Qd (Van Loan)
};

/// Exact ZOH discretisation of x' = A x + B u + w, E[w wᵀ] = Qc δ(t), over dt seconds.
template <typename Scalar, int NX, int NU>
[[nodiscard]] DiscreteSystem<Scalar, NX, NU> discretize(const Eigen::Matrix<Scalar, NX, NX>& a_c,
                                                        const Eigen::Matrix<Scalar, NX, NU>& b_c,
                                                        const Eigen::Matrix<Scalar, NX, NX>& q_c, Scalar dt) {
  DiscreteSystem<Scalar, NX, NU> out;
  // [A B; 0 0] dt  ->  [Ad Bd; 0 I]
  Eigen::Matrix<Scalar, NX + NU, NX + NU> zoh = Eigen::Matrix<Scalar, NX + NU, NX + NU>::Zero();
  zoh.template topLeftCorner<NX, NX>() = a_c * dt;
  zoh.template topRightCorner<NX, NU>() = b_c * dt;
  const Eigen::Matrix<Scalar, NX + NU, NX + NU> e_zoh = expm<Scalar, NX + NU>(zoh);
  out.a = e_zoh.template topLeftCorner<NX, NX>();
  out.b = e_zoh.template topRightCorner<NX, NU>();
  // Van Loan: [-A Qc; 0 Aᵀ] dt -> [. F12; 0 F22], Ad = F22ᵀ, Qd = Ad F12.
  Eigen::Matrix<Scalar, 2 * NX, 2 * NX> vl = Eigen::Matrix<Scalar, 2 * NX, 2 * NX>::Zero();
  vl.template topLeftCorner<NX, NX>() = -a_c * dt;
  vl.template topRightCorner<NX, NX>() = q_c * dt;
  vl.template bottomRightCorner<NX, NX>() = a_c.transpose() * dt;
  const Eigen::Matrix<Scalar, 2 * NX, 2 * NX> e_vl = expm<Scalar, 2 * NX>(vl);
  const Eigen::Matrix<Scalar, NX, NX> f12 = e_vl.template topRightCorner<NX, NX>();
  out.q = out.a.lazyProduct(f12);
  out.q = (out.q + out.q.transpose()) * Scalar(0.5);
  return out;
}

}  // namespace lucid::estimator
