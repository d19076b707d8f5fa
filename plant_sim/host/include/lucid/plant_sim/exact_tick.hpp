// SPDX-License-Identifier: MIT
#pragma once
// One control tick of a linear plant as an exact linear map (host side: built with expm).
//
// With a linear strap and no Coulomb friction the plant of two_mass_plant.hpp is linear in its
// state z = (x_r, xd_r, x_h, xd_h, f_a, fd_a), the held command u = sat(f_cmd) and f_h:
//   z' = A z + b_u u + b_h f_h(t)
// Over each sub-step of h seconds f_h is taken as the quadratic through its values at the
// start, middle and end (the three RK4 reads of it), f_h(s) = p0 + p1 s + p2 s^2 / 2, and
// (p0, p1, p2) as an exosystem p0' = p1, p1' = p2, p2' = 0. Then exp([A b_u b_h 0 0; 0 ...] h)
// gives the sub-step exactly (Van Loan's augmentation, as estimator/discretize.hpp's ZOH):
//   z(h) = Phi z + g_u u + g_0 p0 + g_1 p1 + g_2 p2,
// and p0 = f_0, p1 = (-3 f_0 + 4 f_1 - f_2) / h, p2 = 4 (f_0 - 2 f_1 + f_2) / h^2 turn the g's
// into weights of the three values (Simpson's 1/6, 4/6, 1/6 to first order). The sub-steps of
// a tick compose, once, into
//   z_{k+1} = Phi^n z_k + G_u u + sum_j G_j f_h(t_k + j h / 2),  j = 0 .. 2n.
// The state's error is then only f_h's interpolation (what RK4 also reads of it): no
// truncation error at any stiffness or actuator bandwidth. A tick costs one 6x6 product and
// 2n + 2 axpys: no sine, no spring call, no allocation. For a sum of sines the 2n + 1 values
// need not be formed at all: sin(theta + j w d) = sin(theta) cos(j w d) + cos(theta) sin(j w d),
// so a term's whole forcing is sin(theta) S + cos(theta) C with S, C from sine_response().

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "lucid/estimator/discretize.hpp"
#include "lucid/plant_sim/two_mass_plant.hpp"

namespace lucid::plant_sim {

class ExactTick {
 public:
  static constexpr int kStates = 6;
  using Vector = Eigen::Matrix<double, kStates, 1>;
  using Matrix = Eigen::Matrix<double, kStates, kStates>;

  /// True when the plant is linear, so the map is exact: a linear strap, no Coulomb friction.
  [[nodiscard]] static bool applies(const PlantParams& p) {
    return p.spring_shape == estimator::SpringShape::kLinear && !(p.robot_coulomb_n > 0.0);
  }

  /// The map of one tick of dt_s seconds in `substeps` (>= 1) quadratic pieces of f_h.
  ExactTick(const PlantParams& p, double dt_s, int substeps)
      : inputs_(Vector::Zero()), sample_step_s_(0.5 * dt_s / substeps) {
    constexpr int kU = kStates, kP0 = kStates + 1, kP1 = kStates + 2, kP2 = kStates + 3, kAug = kStates + 4;
    constexpr int kXr = 0, kXdR = 1, kXh = 2, kXdH = 3, kFa = 4, kFdA = 5;
    const double h = dt_s / substeps;
    const double k = p.stiffness_n_per_m, c = p.damping_n_s_per_m, b = p.robot_friction_n_s_per_m;
    const double mr = p.robot_mass_kg, mh = p.human_mass_kg;
    Eigen::Matrix<double, kAug, kAug> m = Eigen::Matrix<double, kAug, kAug>::Zero();
    m(kXr, kXdR) = 1.0;
    m(kXdR, kXr) = -k / mr;
    m(kXdR, kXdR) = -(c + b) / mr;
    m(kXdR, kXh) = k / mr;
    m(kXdR, kXdH) = c / mr;
    m(kXh, kXdH) = 1.0;
    m(kXdH, kXr) = k / mh;
    m(kXdH, kXdR) = c / mh;
    m(kXdH, kXh) = -k / mh;
    m(kXdH, kXdH) = -c / mh;
    m(kXdH, kP0) = 1.0 / mh;
    if (p.actuator_bandwidth_hz > 0.0) {  // f_r = f_a, driven towards u
      const double w = 2.0 * M_PI * p.actuator_bandwidth_hz;
      m(kXdR, kFa) = 1.0 / mr;
      m(kFa, kFdA) = 1.0;
      m(kFdA, kFa) = -w * w;
      m(kFdA, kFdA) = -2.0 * p.actuator_damping_ratio * w;
      m(kFdA, kU) = w * w;
    } else {  // f_r = u; f_a and fd_a stay as they are
      m(kXdR, kU) = 1.0 / mr;
    }
    m(kP0, kP1) = 1.0;
    m(kP1, kP2) = 1.0;
    const Eigen::Matrix<double, kAug, kAug> e = estimator::expm<double, kAug>(m * h);
    const Matrix phi = e.topLeftCorner<kStates, kStates>();
    const Vector g_u = e.block<kStates, 1>(0, kU), g0 = e.block<kStates, 1>(0, kP0), g1 = e.block<kStates, 1>(0, kP1),
                 g2 = e.block<kStates, 1>(0, kP2);
    const Vector w_start = g0 - 3.0 / h * g1 + 4.0 / (h * h) * g2;  // weight of f_h at the start
    const Vector w_mid = 4.0 / h * g1 - 8.0 / (h * h) * g2;         // at the middle
    const Vector w_end = -1.0 / h * g1 + 4.0 / (h * h) * g2;        // at the end
    // Compose: after sub-step i, z = Phi z + g_u u + the three weights on values 2i, 2i+1, 2i+2.
    phi_ = Matrix::Identity();
    const auto pieces = static_cast<std::size_t>(substeps);
    force_weights_.assign(2 * pieces + 1, Vector::Zero());
    for (std::size_t i = 0; i < pieces; ++i) {
      phi_ = (phi * phi_).eval();
      inputs_ = phi * inputs_ + g_u;
      for (auto& w : force_weights_) w = (phi * w).eval();
      force_weights_[2 * i] += w_start;
      force_weights_[2 * i + 1] += w_mid;
      force_weights_[2 * i + 2] += w_end;
    }
  }

  /// The state one tick on, with u = sat(f_cmd) held and f_h at t_k + j h / 2 in f_h[0 .. 2n].
  [[nodiscard]] PlantState step(const PlantState& s, double u, const double* f_h) const {
    Vector forcing = Vector::Zero();
    for (std::size_t j = 0; j < force_weights_.size(); ++j) forcing += force_weights_[j] * f_h[j];
    return step_forced(s, u, forcing);
  }

  /// The same with f_h's whole contribution over the tick given: sum_j G_j f_h(t_k + j h / 2).
  [[nodiscard]] PlantState step_forced(const PlantState& s, double u, const Vector& forcing) const {
    Vector z;
    z << s.x_r, s.xd_r, s.x_h, s.xd_h, s.f_a, s.fd_a;
    const Vector next = phi_ * z + inputs_ * u + forcing;
    return {next(0), next(1), next(2), next(3), next(4), next(5)};
  }

  /// The forcing of f_h = sin(theta + omega (t - t_k)) over a tick is sin(theta) sin_weight +
  /// cos(theta) cos_weight; of a constant f_h = 1 it is constant_response().
  struct SineResponse {
    Vector sin_weight;
    Vector cos_weight;
  };
  [[nodiscard]] SineResponse sine_response(double omega_rad_per_s) const {
    SineResponse r{Vector::Zero(), Vector::Zero()};
    for (std::size_t j = 0; j < force_weights_.size(); ++j) {
      const double angle = omega_rad_per_s * sample_step_s_ * static_cast<double>(j);
      r.sin_weight += force_weights_[j] * std::cos(angle);
      r.cos_weight += force_weights_[j] * std::sin(angle);
    }
    return r;
  }
  [[nodiscard]] Vector constant_response() const {
    Vector r = Vector::Zero();
    for (const auto& w : force_weights_) r += w;
    return r;
  }

  /// Phi^n, the state's transition over a tick.
  [[nodiscard]] const Matrix& transition() const { return phi_; }

 private:
  Matrix phi_;
  Vector inputs_;                      ///< G_u: the held command's weight
  std::vector<Vector> force_weights_;  ///< G_j: the weight of f_h's j-th value over the tick
  double sample_step_s_;               ///< h / 2: the spacing of f_h's values
};

}  // namespace lucid::plant_sim
