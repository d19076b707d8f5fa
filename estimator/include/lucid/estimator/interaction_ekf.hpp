// SPDX-License-Identifier: MIT
#pragma once
// Extended Kalman filter on the two-mass bench with a (possibly nonlinear) strap whose
// parameters may be states (issue "Estimator" 3d and 3e). One model covers both:
//
//   f_i   = s g(u) + c u' + f_0,       u = x_r - x_h   (g: spring.hpp; s = 1 is the nominal K)
//   m_r x_r'' = f_r - f_i - b_r x_r'   m_h x_h'' = f_h + f_i
//   f_h, s, c, f_0: random walks (s, c, f_0 adapt only when enabled; else fixed at nominal)
//
// State [x_r, x_r', x_h, x_h', f_h, s, c, f_0]; rows [x_r, x_r', x_r'', x_h, x_h', x_h'', f_i]
// as in the bench model (accelerations with the input feed-through). Prediction: RK4 of the
// nonlinear dynamics over one tick; covariance with the Jacobian's transition to third order
// (Φ = I + F dt + (F dt)²/2 + (F dt)³/6; ‖F dt‖ ~ 1e-2 at 5 kHz) and Q to the same order
// (Van Loan series). Update: the innovation z - h(x) with H = ∂h/∂x through the Joseph-form
// core. Fixed-size Eigen, no heap, no I/O: it builds for the MCU, though its per-tick
// linearisation costs more than the linear bench filter.
//
// "Adaptive" (3d) = linear spring with s, c, f_0 adapting; "nonlinear" (3e) = a cubic, quintic
// or log spring, its scale s adapting. With nothing adapting and the linear spring it is the
// thesis's linear filter; a human-force model (3a: offset + sum of sines, evaluated at the
// filter's own clock) then enters as the extra row f_h = f_h,model(t) with std
// human_model_std_n: small trusts the model, large ignores it.

#include <cmath>
#include <cstdint>

#include "lucid/core/sensor_bits.hpp"
#include "lucid/core/spring.hpp"
#include "lucid/estimator/bench_estimator.hpp"
#include "lucid/estimator/kalman_filter.hpp"

namespace lucid::estimator::ekf {

enum State : int { kXr = 0, kXdR, kXh, kXdH, kFh, kScale, kDamping, kOffset, kStateSize };
/// The bench rows, then the human-force model's pseudo-measurement.
constexpr int kRowFhModel = bench::kRowCount;
constexpr int kRowCount = bench::kRowCount + 1;
constexpr int kMaxHumanModelTerms = 4;

/// f_h,model(t) = offset + sum a_k sin(2 pi f_k t + phi_k) (thesis §3.2.1's human models).
template <typename Scalar>
struct HumanForceModel {
  int terms = 0;  ///< 0..kMaxHumanModelTerms; no model when 0 and offset 0 and !enabled
  bool enabled = false;
  Scalar offset_n = Scalar(0);
  Scalar amplitude_n[kMaxHumanModelTerms] = {};
  Scalar frequency_hz[kMaxHumanModelTerms] = {};
  Scalar phase_rad[kMaxHumanModelTerms] = {};
  Scalar std_n = Scalar(1);  ///< R of the pseudo-measurement

  [[nodiscard]] Scalar at(Scalar t_s) const {
    Scalar f = offset_n;
    for (int k = 0; k < terms; ++k) {
      f += amplitude_n[k] * std::sin(Scalar(6.283185307179586) * frequency_hz[k] * t_s + phase_rad[k]);
    }
    return f;
  }
};
using bench::kRowFi;
using bench::kRowXddH;
using bench::kRowXddR;
using bench::kRowXdH;
using bench::kRowXdR;
using bench::kRowXh;
using bench::kRowXr;

template <typename Scalar>
struct Config {
  Spring<Scalar> spring;  ///< the model's spring shape and nominal K (s = 1)
  Scalar robot_mass_kg;
  Scalar human_mass_kg;
  Scalar damping_n_s_per_m;         ///< nominal c (initial value of the damping state)
  Scalar robot_friction_n_s_per_m;  ///< b_r
  Scalar dt_s;
  Scalar acceleration_process_std;   ///< Q: unmodelled acceleration, m/s^2/sqrt(s)
  Scalar human_force_rate_std;       ///< Q: f_h random walk, N/sqrt(s)
  Scalar scale_rate_std;             ///< Q: s random walk, 1/sqrt(s) (0: s fixed)
  Scalar damping_rate_std;           ///< Q: c random walk, N s/m/sqrt(s) (0: c fixed)
  Scalar offset_rate_std;            ///< Q: f_0 random walk, N/sqrt(s) (0: f_0 fixed)
  Scalar row_std[bench::kRowCount];  ///< R: std of each sensor row
  HumanForceModel<Scalar> human_model;
  uint32_t use_bits;  ///< sensor_bit::* the filter may use
  Scalar initial_position_std_m;
  Scalar initial_velocity_std_m_per_s;
  Scalar initial_force_std_n;
  Scalar initial_scale_std;  ///< P0 of s (0 with scale_rate_std 0: fixed)
  Scalar initial_damping_std;
  Scalar initial_offset_std;
  Scalar nis_gate_by_dof[kRowCount + 1];
  int max_prediction_ticks;
  bench::Limits<Scalar> limits;
};

template <typename Scalar>
struct Output {
  Scalar f_i, fd_i, f_h, var_f_i;
  Scalar xd_r, xdd_r, xd_h, xdd_h;
  Scalar scale, damping_n_s_per_m, offset_n;  ///< the strap parameters now
  Scalar nis;
  int nis_dof;
  uint32_t status;  ///< estimate_status::*
};

template <typename Scalar>
class Estimator {
 public:
  using Filter = KalmanFilter<Scalar, kStateSize, 1, kRowCount>;
  using Vec = typename Filter::State;
  using Mat = typename Filter::Covariance;
  using Row = Eigen::Matrix<Scalar, 1, kStateSize>;

  explicit Estimator(const Config<Scalar>& c) : c_(c) {
    r_.setZero();
    for (int j = 0; j < bench::kRowCount; ++j) r_(j, j) = c_.row_std[j] * c_.row_std[j];
    r_(kRowFhModel, kRowFhModel) = c_.human_model.std_n * c_.human_model.std_n;
    qc_.setZero();
    const Scalar qa = c_.acceleration_process_std * c_.acceleration_process_std;
    qc_(kXdR, kXdR) = qa;
    qc_(kXdH, kXdH) = qa;
    qc_(kFh, kFh) = c_.human_force_rate_std * c_.human_force_rate_std;
    qc_(kScale, kScale) = c_.scale_rate_std * c_.scale_rate_std;
    qc_(kDamping, kDamping) = c_.damping_rate_std * c_.damping_rate_std;
    qc_(kOffset, kOffset) = c_.offset_rate_std * c_.offset_rate_std;
  }

  [[nodiscard]] bool initialised() const { return initialised_; }
  [[nodiscard]] const Filter& filter() const { return filter_; }
  [[nodiscard]] int64_t resets() const { return resets_; }

  void step(const bench::Sample<Scalar>& s, Output<Scalar>& out, int64_t elapsed_ticks = 1) {
    out.status = 0;
    out.nis = Scalar(0);
    out.nis_dof = 0;
    typename Filter::Measurement z;
    Scalar f_r = Scalar(0);
    uint32_t mask = bench::select_rows(s, c_.use_bits, c_.limits, last_f_r_, z, f_r, out.status);
    last_f_r_ = f_r;
    ticks_ += elapsed_ticks;
    z(kRowFhModel) = Scalar(0);
    const bool input_ok = (s.valid & sensor_bit::kFr) == 0U || plausible(s.f_r, c_.limits.force_n);
    if (c_.human_model.enabled && input_ok) {
      z(kRowFhModel) = c_.human_model.at(static_cast<Scalar>(ticks_) * c_.dt_s);
      mask |= 1U << static_cast<unsigned>(kRowFhModel);
    }

    if (!initialised_) {
      if (!try_initialise(z, mask)) {
        out.status |= estimate_status::kNotInitialised;
        write_output(f_r, out);
        return;
      }
    } else if (elapsed_ticks > c_.max_prediction_ticks || elapsed_ticks < 1) {
      out.status |= estimate_status::kStaleInput;
      restart(z, mask, out);
    } else {
      for (int64_t i = 0; i < elapsed_ticks; ++i) predict(f_r);
      Eigen::Matrix<Scalar, kRowCount, kStateSize> h;
      typename Filter::Measurement predicted;
      measure(filter_.state(), f_r, predicted, h);
      int rows = 0;
      for (uint32_t m = mask; m != 0U; m >>= 1U) rows += static_cast<int>(m & 1U);
      const auto r = filter_.update_innovation(z - predicted, h, r_, mask, c_.nis_gate_by_dof[rows]);
      out.nis = r.nis;
      out.nis_dof = r.dof;
      if (r.status == UpdateStatus::kGated) out.status |= estimate_status::kGatedOutlier;
      if (r.status == UpdateStatus::kNotPositive || !filter_.healthy(c_.limits.max_variance)) {
        out.status |= estimate_status::kDiverged;
        restart(z, mask, out);
      }
    }
    write_output(f_r, out);
  }

  // The model's pieces, public for tests (finite-difference checks).
  /// f_i and its gradient ∂f_i/∂x (grad may be null).
  Scalar interaction(const Vec& x, Row* grad) const {
    const Scalar u = x(kXr) - x(kXh);
    const Scalar ud = x(kXdR) - x(kXdH);
    const Scalar g = c_.spring.force(u);
    if (grad != nullptr) {
      const Scalar sg = x(kScale) * c_.spring.slope(u);
      grad->setZero();
      (*grad)(kXr) = sg;
      (*grad)(kXh) = -sg;
      (*grad)(kXdR) = x(kDamping);
      (*grad)(kXdH) = -x(kDamping);
      (*grad)(kScale) = g;
      (*grad)(kDamping) = ud;
      (*grad)(kOffset) = Scalar(1);
    }
    return x(kScale) * g + x(kDamping) * ud + x(kOffset);
  }

 private:
  static bool plausible(Scalar v, Scalar limit) { return std::isfinite(v) && std::fabs(v) <= limit; }

  void restart(const typename Filter::Measurement& z, uint32_t mask, Output<Scalar>& out) {
    ++resets_;
    initialised_ = false;
    if (!try_initialise(z, mask)) out.status |= estimate_status::kNotInitialised;
  }

 public:
  /// Continuous dynamics (parameters constant over the tick).
  Vec derivative(const Vec& x, Scalar f_r) const {
    const Scalar f_i = interaction(x, nullptr);
    Vec d = Vec::Zero();
    d(kXr) = x(kXdR);
    d(kXdR) = (f_r - f_i - c_.robot_friction_n_s_per_m * x(kXdR)) / c_.robot_mass_kg;
    d(kXh) = x(kXdH);
    d(kXdH) = (x(kFh) + f_i) / c_.human_mass_kg;
    return d;
  }

  /// Jacobian of the dynamics.
  Mat jacobian(const Vec& x) const {
    Row fi;
    (void)interaction(x, &fi);
    Mat f = Mat::Zero();
    f(kXr, kXdR) = Scalar(1);
    f.row(kXdR) = -fi / c_.robot_mass_kg;
    f(kXdR, kXdR) -= c_.robot_friction_n_s_per_m / c_.robot_mass_kg;
    f(kXh, kXdH) = Scalar(1);
    f.row(kXdH) = fi / c_.human_mass_kg;
    f(kXdH, kFh) += Scalar(1) / c_.human_mass_kg;
    return f;
  }

 private:
  void predict(Scalar f_r) {
    const Vec& x = filter_.state();
    const Scalar h = c_.dt_s;
    const Vec k1 = derivative(x, f_r);
    const Vec k2 = derivative(x + Scalar(0.5) * h * k1, f_r);
    const Vec k3 = derivative(x + Scalar(0.5) * h * k2, f_r);
    const Vec k4 = derivative(x + h * k3, f_r);
    const Vec x_next = x + (h / Scalar(6)) * (k1 + Scalar(2) * k2 + Scalar(2) * k3 + k4);
    const Mat fdt = jacobian(x) * h;
    const Mat fdt2 = fdt * fdt;
    const Mat phi = Mat::Identity() + fdt + fdt2 * Scalar(0.5) + fdt2 * fdt * (Scalar(1) / Scalar(6));
    const Mat f = fdt / h;
    const Mat fq = f * qc_;
    const Mat qd =
        qc_ * h + (fq + fq.transpose()) * (h * h * Scalar(0.5)) + f * qc_ * f.transpose() * (h * h * h / Scalar(3));
    filter_.predict_linearised(x_next, phi, qd);
  }

 public:
  /// h(x) and its Jacobian.
  void measure(const Vec& x, Scalar f_r, typename Filter::Measurement& zp,
               Eigen::Matrix<Scalar, kRowCount, kStateSize>& h) const {
    Row fi;
    const Scalar f_i = interaction(x, &fi);
    const Scalar b = c_.robot_friction_n_s_per_m;
    h.setZero();
    zp(kRowXr) = x(kXr);
    h(kRowXr, kXr) = Scalar(1);
    zp(kRowXdR) = x(kXdR);
    h(kRowXdR, kXdR) = Scalar(1);
    zp(kRowXddR) = (f_r - f_i - b * x(kXdR)) / c_.robot_mass_kg;
    h.row(kRowXddR) = -fi / c_.robot_mass_kg;
    h(kRowXddR, kXdR) -= b / c_.robot_mass_kg;
    zp(kRowXh) = x(kXh);
    h(kRowXh, kXh) = Scalar(1);
    zp(kRowXdH) = x(kXdH);
    h(kRowXdH, kXdH) = Scalar(1);
    zp(kRowXddH) = (x(kFh) + f_i) / c_.human_mass_kg;
    h.row(kRowXddH) = fi / c_.human_mass_kg;
    h(kRowXddH, kFh) += Scalar(1) / c_.human_mass_kg;
    zp(kRowFi) = f_i;
    h.row(kRowFi) = fi;
    zp(kRowFhModel) = x(kFh);
    h(kRowFhModel, kFh) = Scalar(1);
  }

 private:
  bool try_initialise(const typename Filter::Measurement& z, uint32_t mask) {
    const auto has = [mask](int row) { return ((mask >> static_cast<unsigned>(row)) & 1U) != 0U; };
    if (!has(kRowXr)) return false;
    Vec x0 = Vec::Zero();
    Mat p0 = Mat::Zero();
    const Scalar vel_var = c_.initial_velocity_std_m_per_s * c_.initial_velocity_std_m_per_s;
    const Scalar pos_var = c_.initial_position_std_m * c_.initial_position_std_m;
    x0(kXr) = z(kRowXr);
    p0(kXr, kXr) = r_(kRowXr, kRowXr);
    x0(kXdR) = has(kRowXdR) ? z(kRowXdR) : Scalar(0);
    p0(kXdR, kXdR) = has(kRowXdR) ? r_(kRowXdR, kRowXdR) : vel_var;
    x0(kXh) = has(kRowXh) ? z(kRowXh) : z(kRowXr);  // no human position: assume an unloaded strap
    p0(kXh, kXh) = has(kRowXh) ? r_(kRowXh, kRowXh) : pos_var;
    x0(kXdH) = has(kRowXdH) ? z(kRowXdH) : x0(kXdR);
    p0(kXdH, kXdH) = has(kRowXdH) ? r_(kRowXdH, kRowXdH) : vel_var;
    p0(kFh, kFh) = c_.initial_force_std_n * c_.initial_force_std_n;
    if (has(kRowFhModel)) {
      x0(kFh) = z(kRowFhModel);
      p0(kFh, kFh) = r_(kRowFhModel, kRowFhModel);
    }
    x0(kScale) = Scalar(1);
    p0(kScale, kScale) = c_.initial_scale_std * c_.initial_scale_std;
    x0(kDamping) = c_.damping_n_s_per_m;
    p0(kDamping, kDamping) = c_.initial_damping_std * c_.initial_damping_std;
    p0(kOffset, kOffset) = c_.initial_offset_std * c_.initial_offset_std;
    filter_.reset(x0, p0);
    initialised_ = true;
    return true;
  }

  void write_output(Scalar f_r, Output<Scalar>& out) const {
    const Vec& x = filter_.state();
    Row fi;
    out.f_i = interaction(x, &fi);
    out.var_f_i = (fi * filter_.covariance() * fi.transpose())(0, 0);
    out.f_h = x(kFh);
    out.xd_r = x(kXdR);
    out.xd_h = x(kXdH);
    out.xdd_r = (f_r - out.f_i - c_.robot_friction_n_s_per_m * x(kXdR)) / c_.robot_mass_kg;
    out.xdd_h = (x(kFh) + out.f_i) / c_.human_mass_kg;
    const Scalar u = x(kXr) - x(kXh);
    out.fd_i = x(kScale) * c_.spring.slope(u) * (x(kXdR) - x(kXdH)) + x(kDamping) * (out.xdd_r - out.xdd_h);
    out.scale = x(kScale);
    out.damping_n_s_per_m = x(kDamping);
    out.offset_n = x(kOffset);
  }

  Config<Scalar> c_;
  Filter filter_;
  Eigen::Matrix<Scalar, kRowCount, kRowCount> r_;
  Mat qc_;
  bool initialised_ = false;
  Scalar last_f_r_ = Scalar(0);
  int64_t resets_ = 0;
  int64_t ticks_ = -1;  ///< the filter's clock: the first sample is t = 0
};

}  // namespace lucid::estimator::ekf
