// SPDX-License-Identifier: MIT
#pragma once
// The two-mass bench of thesis §2.1 with spring and damper, a second-order actuator with
// saturation, integrated with fixed-step RK4. Pure and allocation-free; header-only.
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

  /// tick() with f_h from `next_half_step()`, which returns f_h at t, t + h/2, t + h, ... in turn
  /// (2 substeps + 1 calls): a human force that is cheaper to walk than to evaluate, as
  /// SumOfSines::Walk.
  template <typename NextHalfStep>
  [[nodiscard]] PlantState tick_walking(const PlantState& s, double dt, int substeps, double f_cmd,
                                        NextHalfStep&& next_half_step) const {
    PlantState x = s;
    const double h = dt / substeps;
    double fh0 = next_half_step();
    for (int i = 0; i < substeps; ++i) {
      const double fh1 = next_half_step();
      const double fh2 = next_half_step();
      x = rk4_step(x, h, f_cmd, fh0, fh1, fh2);
      fh0 = fh2;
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

  /// Each term's rotation by one step of `step_s` seconds (Walk), computed once.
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

  /// f_h at t0, t0 + step, t0 + 2 step, ... (next() returns one and moves on): one sine and
  /// cosine per term at t0, then a rotation per value (4 multiplications per term) instead of a
  /// sine. Within n ulp of each amplitude of operator() after n steps, so a walk is meant to be
  /// short (one tick's RK4 sub-steps) and started again from t0.
  class Walk {
   public:
    Walk(const SumOfSines& f, const Rotation& r, double t0) : f_(f), r_(r) {
      for (std::size_t i = 0; i < f.count_; ++i) {
        const double angle = f.omega_[i] * t0 + f.phase_[i];
        sin_[i] = std::sin(angle);
        cos_[i] = std::cos(angle);
      }
    }
    [[nodiscard]] double next() {
      double v = f_.offset_n_;
      for (std::size_t i = 0; i < f_.count_; ++i) {
        v += f_.amplitude_[i] * sin_[i];
        const double s = sin_[i] * r_.cos_step[i] + cos_[i] * r_.sin_step[i];
        cos_[i] = cos_[i] * r_.cos_step[i] - sin_[i] * r_.sin_step[i];
        sin_[i] = s;
      }
      return v;
    }

   private:
    const SumOfSines& f_;
    const Rotation& r_;
    std::array<double, kMaxTerms> sin_{};
    std::array<double, kMaxTerms> cos_{};
  };

 private:
  double offset_n_ = 0.0;
  std::size_t count_ = 0;
  std::array<double, kMaxTerms> amplitude_{};
  std::array<double, kMaxTerms> omega_{};
  std::array<double, kMaxTerms> phase_{};
};

}  // namespace lucid::plant_sim
