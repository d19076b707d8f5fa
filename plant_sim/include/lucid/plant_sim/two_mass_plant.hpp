// SPDX-License-Identifier: MIT
#pragma once
// The two-mass bench of thesis §2.1 with spring and damper, a second-order actuator with
// saturation, integrated with fixed-step RK4 (a linear one is stepped by its exact map on the
// host: plant_sim/host/.../exact_tick.hpp). Pure and allocation-free; header-only.
//
//   f_i       = g(x_r - x_h) + c (xd_r - xd_h)     (g = K u, or a nonlinear strap: estimator/spring.hpp)
//   m_r xdd_r = f_a - f_i - b_r xd_r - F_c tanh(xd_r / v_c)   (smooth Coulomb friction; F_c = 0: none)
//   m_h xdd_h = f_h + f_i
//   actuator:  f_a'' = w^2 (sat(f_cmd) - f_a) - 2 zeta w f_a'   (bandwidth w; ideal: f_a = sat(f_cmd))

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include "lucid/core/spring.hpp"

namespace lucid::plant_sim {

struct PlantParams {
  double robot_mass_kg = 16.0;
  double human_mass_kg = 8.9;
  double stiffness_n_per_m = 10000.0;
  estimator::SpringShape spring_shape = estimator::SpringShape::kLinear;  ///< true strap shape
  double spring_reference_m = 0.003;                                      ///< u0 of the nonlinear shapes
  double damping_n_s_per_m = 175.0;
  double robot_friction_n_s_per_m = 0.0;
  double robot_coulomb_n = 0.0;                  ///< F_c; with a small v_c it holds the robot like stiction
  double robot_coulomb_velocity_m_per_s = 1e-4;  ///< v_c (the step needs h << m_r v_c / F_c)
  double force_limit_n = 250.0;
  double actuator_bandwidth_hz = 0.0;  ///< 0: ideal actuator
  double actuator_damping_ratio = 0.7;
};

/// Plant state. Named fields, no magic indices.
struct PlantState {
  double x_r = 0.0;   ///< m
  double xd_r = 0.0;  ///< m/s
  double x_h = 0.0;   ///< m
  double xd_h = 0.0;  ///< m/s
  double f_a = 0.0;   ///< actuator force, N (used only with actuator dynamics)
  double fd_a = 0.0;  ///< its rate, N/s
};

/// Derived quantities at one instant.
struct PlantOutputs {
  double f_i;    ///< interaction force, N
  double f_r;    ///< force the actuator applies, N
  double xdd_r;  ///< m/s^2
  double xdd_h;  ///< m/s^2
};

class TwoMassPlant {
 public:
  explicit TwoMassPlant(const PlantParams& params) : p_(params) {}

  [[nodiscard]] const PlantParams& params() const { return p_; }
  [[nodiscard]] bool ideal_actuator() const { return p_.actuator_bandwidth_hz <= 0.0; }

  /// Command after saturation.
  [[nodiscard]] double saturate(double f_cmd) const { return std::clamp(f_cmd, -p_.force_limit_n, p_.force_limit_n); }

  [[nodiscard]] PlantOutputs outputs(const PlantState& s, double f_cmd, double f_h) const {
    PlantOutputs o{};
    o.f_i = spring().force(s.x_r - s.x_h) + p_.damping_n_s_per_m * (s.xd_r - s.xd_h);
    o.f_r = ideal_actuator() ? saturate(f_cmd) : s.f_a;
    const double coulomb =
        p_.robot_coulomb_n > 0.0 ? p_.robot_coulomb_n * std::tanh(s.xd_r / p_.robot_coulomb_velocity_m_per_s) : 0.0;
    o.xdd_r = (o.f_r - o.f_i - p_.robot_friction_n_s_per_m * s.xd_r - coulomb) / p_.robot_mass_kg;
    o.xdd_h = (f_h + o.f_i) / p_.human_mass_kg;
    return o;
  }

  [[nodiscard]] PlantState derivative(const PlantState& s, double f_cmd, double f_h) const {
    const PlantOutputs o = outputs(s, f_cmd, f_h);
    PlantState d{};
    d.x_r = s.xd_r;
    d.xd_r = o.xdd_r;
    d.x_h = s.xd_h;
    d.xd_h = o.xdd_h;
    if (!ideal_actuator()) {
      const double w = 2.0 * M_PI * p_.actuator_bandwidth_hz;
      d.f_a = s.fd_a;
      d.fd_a = w * w * (saturate(f_cmd) - s.f_a) - 2.0 * p_.actuator_damping_ratio * w * s.fd_a;
    }
    return d;
  }

  /// One RK4 step of h seconds; f_cmd is held, f_h is a function of time evaluated at t, t+h/2, t+h.
  template <typename HumanForce>
  [[nodiscard]] PlantState rk4(const PlantState& s, double t, double h, double f_cmd, const HumanForce& f_h) const {
    return rk4_step(s, h, f_cmd, f_h(t), f_h(t + 0.5 * h), f_h(t + h));
  }

  /// One RK4 step of h seconds with f_h given at its start, middle and end.
  [[nodiscard]] PlantState rk4_step(const PlantState& s, double h, double f_cmd, double fh0, double fh1,
                                    double fh2) const {
    const PlantState k1 = derivative(s, f_cmd, fh0);
    const PlantState k2 = derivative(axpy(s, 0.5 * h, k1), f_cmd, fh1);
    const PlantState k3 = derivative(axpy(s, 0.5 * h, k2), f_cmd, fh1);
    const PlantState k4 = derivative(axpy(s, h, k3), f_cmd, fh2);
    PlantState out = s;
    const double w = h / 6.0;
    out.x_r += w * (k1.x_r + 2.0 * k2.x_r + 2.0 * k3.x_r + k4.x_r);
    out.xd_r += w * (k1.xd_r + 2.0 * k2.xd_r + 2.0 * k3.xd_r + k4.xd_r);
    out.x_h += w * (k1.x_h + 2.0 * k2.x_h + 2.0 * k3.x_h + k4.x_h);
    out.xd_h += w * (k1.xd_h + 2.0 * k2.xd_h + 2.0 * k3.xd_h + k4.xd_h);
    out.f_a += w * (k1.f_a + 2.0 * k2.f_a + 2.0 * k3.f_a + k4.f_a);
    out.fd_a += w * (k1.fd_a + 2.0 * k2.fd_a + 2.0 * k3.fd_a + k4.fd_a);
    return out;
  }

  /// Advances one control tick of dt seconds in `substeps` RK4 steps.
  template <typename HumanForce>
  [[nodiscard]] PlantState tick(const PlantState& s, double t, double dt, int substeps, double f_cmd,
                                const HumanForce& f_h) const {
    PlantState x = s;
    const double h = dt / substeps;
    for (int i = 0; i < substeps; ++i) x = rk4(x, t + i * h, h, f_cmd, f_h);
    return x;
  }

  /// tick() with f_h given at t, t + h/2, t + h, ..., t + dt (2 substeps + 1 values in
  /// `f_h`): a human force that is cheaper to walk than to evaluate (SumOfSines::rotate).
  [[nodiscard]] PlantState tick_sampled(const PlantState& s, double dt, int substeps, double f_cmd,
                                        const double* f_h) const {
    PlantState x = s;
    const double h = dt / substeps;
    for (std::ptrdiff_t i = 0; i < substeps; ++i) {
      x = rk4_step(x, h, f_cmd, f_h[2 * i], f_h[2 * i + 1], f_h[2 * i + 2]);
    }
    return x;
  }

  [[nodiscard]] estimator::Spring<double> spring() const {
    return {p_.spring_shape, p_.stiffness_n_per_m, p_.spring_reference_m};
  }

  /// Mechanical energy (kinetic + linear spring), J; constant for c = b_r = 0 and no external force.
  [[nodiscard]] double energy(const PlantState& s) const {
    const double u = s.x_r - s.x_h;
    return 0.5 * p_.robot_mass_kg * s.xd_r * s.xd_r + 0.5 * p_.human_mass_kg * s.xd_h * s.xd_h +
           0.5 * p_.stiffness_n_per_m * u * u;
  }

 private:
  static PlantState axpy(const PlantState& s, double a, const PlantState& d) {
    return {s.x_r + a * d.x_r,   s.xd_r + a * d.xd_r, s.x_h + a * d.x_h,
            s.xd_h + a * d.xd_h, s.f_a + a * d.f_a,   s.fd_a + a * d.fd_a};
  }
  PlantParams p_;
};

/// f_h(t) = offset + sum_k a_k sin(2 pi f_k t + phi_k), up to kMaxTerms terms.
class SumOfSines {
 public:
  static constexpr std::size_t kMaxTerms = 16;
  SumOfSines() = default;
  SumOfSines(double offset_n, const double* amplitudes_n, const double* frequencies_hz, const double* phases_rad,
             std::size_t count)
      : offset_n_(offset_n), count_(std::min(count, kMaxTerms)) {
    for (std::size_t i = 0; i < count_; ++i) {
      amplitude_[i] = amplitudes_n[i];
      omega_[i] = 2.0 * M_PI * frequencies_hz[i];
      phase_[i] = phases_rad[i];
    }
  }
  [[nodiscard]] double operator()(double t) const {
    double f = offset_n_;
    for (std::size_t i = 0; i < count_; ++i) f += amplitude_[i] * std::sin(omega_[i] * t + phase_[i]);
    return f;
  }

  [[nodiscard]] double offset_n() const { return offset_n_; }
  [[nodiscard]] std::size_t count() const { return count_; }
  [[nodiscard]] double amplitude_n(std::size_t i) const { return amplitude_[i]; }
  [[nodiscard]] double omega_rad_per_s(std::size_t i) const { return omega_[i]; }

  /// Each term's rotation by one step of `step_s` seconds (rotate), computed once.
  struct Rotation {
    std::array<double, kMaxTerms> cos_step{};
    std::array<double, kMaxTerms> sin_step{};
  };
  [[nodiscard]] Rotation rotation(double step_s) const {
    Rotation r;
    for (std::size_t i = 0; i < count_; ++i) {
      r.cos_step[i] = std::cos(omega_[i] * step_s);
      r.sin_step[i] = std::sin(omega_[i] * step_s);
    }
    return r;
  }

  /// Where each term's sine stands: f_h at t0, t0 + step, ... by a rotation per value (4
  /// multiplications per term, rotate()) instead of a sine. Each rotation rounds, so after n of
  /// them the value is within ~n ulp of each amplitude of operator(): a walk is started again
  /// from an exact phase_at() now and then (Simulation: every kReanchorTicks).
  struct Phase {
    std::array<double, kMaxTerms> sin{};
    std::array<double, kMaxTerms> cos{};
  };
  [[nodiscard]] Phase phase_at(double t) const {
    Phase p;
    for (std::size_t i = 0; i < count_; ++i) {
      const double angle = omega_[i] * t + phase_[i];
      p.sin[i] = std::sin(angle);
      p.cos[i] = std::cos(angle);
    }
    return p;
  }
  /// f_h at the phase.
  [[nodiscard]] double value(const Phase& p) const {
    double v = offset_n_;
    for (std::size_t i = 0; i < count_; ++i) v += amplitude_[i] * p.sin[i];
    return v;
  }
  /// Moves the phase on by the rotation's step.
  void rotate(Phase& p, const Rotation& r) const {
    for (std::size_t i = 0; i < count_; ++i) {
      const double s = p.sin[i] * r.cos_step[i] + p.cos[i] * r.sin_step[i];
      p.cos[i] = p.cos[i] * r.cos_step[i] - p.sin[i] * r.sin_step[i];
      p.sin[i] = s;
    }
  }

 private:
  double offset_n_ = 0.0;
  std::size_t count_ = 0;
  std::array<double, kMaxTerms> amplitude_{};
  std::array<double, kMaxTerms> omega_{};
  std::array<double, kMaxTerms> phase_{};
};

}  // namespace lucid::plant_sim
