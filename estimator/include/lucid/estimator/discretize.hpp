// SPDX-License-Identifier: MIT
#pragma once
// Exact discretisation of continuous linear models (host side; the MCU receives the result).
//   expm:         matrix exponential, Padé(13) scaling and squaring (Higham 2005, Alg. 2.3)
//   zoh:          x' = A x + B u with u held over dt  ->  Ad = e^{A dt}, Bd = ∫ e^{A s} ds B
//   van_loan:     white process noise of spectral density Qc -> Qd = ∫ e^{A s} Qc e^{Aᵀ s} ds
// Fixed-size Eigen only: no heap. Header-only.

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>

namespace lucid::estimator {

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
  const Mat a2 = a * a;
  const Mat a4 = a2 * a2;
  const Mat a6 = a4 * a2;
  const auto c = [&](int i) { return static_cast<Scalar>(kPade13[i]); };
  const Mat u_inner = a6 * (c(13) * a6 + c(11) * a4 + c(9) * a2) + c(7) * a6 + c(5) * a4 + c(3) * a2 + c(1) * ident;
  const Mat u = a * u_inner;
  const Mat v = a6 * (c(12) * a6 + c(10) * a4 + c(8) * a2) + c(6) * a6 + c(4) * a4 + c(2) * a2 + c(0) * ident;
  Mat result = (v - u).partialPivLu().solve(v + u);
  for (int i = 0; i < squarings; ++i) result = result * result;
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
  out.q = out.a * f12;
  out.q = (out.q + out.q.transpose()) * Scalar(0.5);
  return out;
}

}  // namespace lucid::estimator
