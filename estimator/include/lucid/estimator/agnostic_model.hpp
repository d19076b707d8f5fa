// SPDX-License-Identifier: MIT
#pragma once
// Attachment-agnostic model (issue "Estimator" 3c): the interaction force is a state of its
// own (integrated random walk), tied to the robot's calibrated dynamics. No strap model is
// needed, so an unknown or nonlinear strap no longer dominates the error (thesis §3.3).
//
//   state x = [x_r, xd_r, f_i, fd_i]      (m, m/s, N, N/s)
//   input u = [f_r, s_c, 1]               s_c = tanh(xd_r / v_c): smooth Coulomb direction
//                                         (portable_tanh: the board's float build equals the host's)
//   m xdd_r = f_r - f_i - b xd_r - F_c s_c - f_0      (f_0: offset between f_r and f_i sensors)
//   d fd_i/dt = w_f                        (force jerk noise)
//   z = [x_r, xd_r, xdd_r, f_spring, f_regression] = C x + D u
// f_spring is an optional pseudo-measurement of f_i from a calibrated strap model;
// f_regression one from a calibrated linear-in-parameters model of the measured signals
// (Regression below: robot dynamics, a position-dependent force, the human side and the
// strap; `lucid calibrate` fits it by least squares on the training rows).

#include <Eigen/Core>
#include <cmath>
#include <cstdint>

#include "lucid/estimator/discretize.hpp"
#include "lucid/estimator/kalman_filter.hpp"
#include "lucid/estimator/portable_math.hpp"

namespace lucid::estimator::agnostic {

enum State : int { kXr = 0, kXdR, kFi, kFdI, kStateSize };
enum InputIndex : int { kInFr = 0, kInCoulomb, kInOne, kInputSize };
enum Row : int { kRowXr = 0, kRowXdR, kRowXddR, kRowSpring, kRowRegression, kRowCount };

/// Terms of the regression pseudo-measurement f_i = sum theta_j phi_j (p: normalised x_r).
enum RegressionTerm : int {
  kTermFr = 0,
  kTermXddR,
  kTermXdR,
  kTermCoulomb,  ///< tanh(xd_r / v_c)
  kTermOne,
  kTermP,  ///< p = (x_r - mean) / scale: a position-dependent force (cogging, cable drag)
  kTermP2,
  kTermP3,
  kTermXdH,
  kTermXddH,
  kTermDeflection,  ///< x_r - x_h (its rate is xd_r - xd_h: already in the basis)
  kRegressionTerms
};

template <typename Scalar>
struct Dynamics {
  Scalar mass_kg;                   ///< effective robot mass m, kg
  Scalar viscous_n_s_per_m;         ///< b, N·s/m
  Scalar coulomb_n;                 ///< F_c, N
  Scalar coulomb_velocity_m_per_s;  ///< v_c of tanh(xd_r / v_c), m/s
  Scalar force_offset_n;            ///< f_0, N
};

template <typename Scalar>
struct Noise {
  Scalar position_std_m;
  Scalar velocity_std_m_per_s;
  Scalar acceleration_std_m_per_s2;
  Scalar spring_std_n;                       ///< std of the strap pseudo-measurement, N
  Scalar regression_std_n;                   ///< std of the regression pseudo-measurement, N
  Scalar acceleration_process_std_m_per_s2;  ///< (m/s^2)/sqrt(Hz)
  Scalar force_jerk_std;                     ///< N/s^2/sqrt(Hz) of the f_i random walk's rate
};

template <typename Scalar>
using Model = LinearModel<Scalar, kStateSize, kInputSize, kRowCount>;

/// Smooth Coulomb direction input.
template <typename Scalar>
[[nodiscard]] Scalar coulomb_direction(Scalar xd_r, const Dynamics<Scalar>& d) {
  return portable_tanh(xd_r / d.coulomb_velocity_m_per_s);
}

template <typename Scalar>
[[nodiscard]] Model<Scalar> discrete(const Dynamics<Scalar>& p, const Noise<Scalar>& n, Scalar dt_s) {
  Eigen::Matrix<Scalar, kStateSize, kStateSize> a = Eigen::Matrix<Scalar, kStateSize, kStateSize>::Zero();
  Eigen::Matrix<Scalar, kStateSize, kInputSize> b = Eigen::Matrix<Scalar, kStateSize, kInputSize>::Zero();
  a(kXr, kXdR) = Scalar(1);
  a(kXdR, kXdR) = -p.viscous_n_s_per_m / p.mass_kg;
  a(kXdR, kFi) = Scalar(-1) / p.mass_kg;
  a(kFi, kFdI) = Scalar(1);
  b(kXdR, kInFr) = Scalar(1) / p.mass_kg;
  b(kXdR, kInCoulomb) = -p.coulomb_n / p.mass_kg;
  b(kXdR, kInOne) = -p.force_offset_n / p.mass_kg;
  Eigen::Matrix<Scalar, kStateSize, kStateSize> q = Eigen::Matrix<Scalar, kStateSize, kStateSize>::Zero();
  q(kXdR, kXdR) = n.acceleration_process_std_m_per_s2 * n.acceleration_process_std_m_per_s2;
  q(kFdI, kFdI) = n.force_jerk_std * n.force_jerk_std;
  const auto sys = discretize<Scalar, kStateSize, kInputSize>(a, b, q, dt_s);
  Model<Scalar> m;
  m.a = sys.a;
  m.b = sys.b;
  m.q = sys.q;
  m.c.setZero();
  m.d.setZero();
  m.c(kRowXr, kXr) = Scalar(1);
  m.c(kRowXdR, kXdR) = Scalar(1);
  m.c.row(kRowXddR) = a.row(kXdR);  // the acceleration row with its input feed-through
  m.d.row(kRowXddR) = b.row(kXdR);
  m.c(kRowSpring, kFi) = Scalar(1);
  m.c(kRowRegression, kFi) = Scalar(1);
  m.r.setZero();
  m.r(kRowXr, kRowXr) = n.position_std_m * n.position_std_m;
  m.r(kRowXdR, kRowXdR) = n.velocity_std_m_per_s * n.velocity_std_m_per_s;
  m.r(kRowXddR, kRowXddR) = n.acceleration_std_m_per_s2 * n.acceleration_std_m_per_s2;
  m.r(kRowSpring, kRowSpring) = n.spring_std_n * n.spring_std_n;
  m.r(kRowRegression, kRowRegression) = n.regression_std_n * n.regression_std_n;
  m.rows = index_rows(m.r);
  return m;
}

/// Strap pseudo-measurement f_spring = K (x_r - x_h) + c (xd_r - xd_h) + offset.
template <typename Scalar>
struct Strap {
  bool enabled;
  Scalar stiffness_n_per_m;
  Scalar damping_n_s_per_m;
  Scalar offset_n;
};

/// Regression pseudo-measurement. Terms whose coefficient is 0 are not evaluated, so their
/// signals may be missing (NaN); a needed signal missing skips the row for that sample.
template <typename Scalar>
struct Regression {
  bool enabled;
  bool replaces_dynamics;  ///< drop the acceleration row (the regression already holds it)
  Scalar coefficient[kRegressionTerms];
  Scalar position_mean_m;
  Scalar position_scale_m;
  Scalar position_min_m;  ///< x_r is clamped to the training range: the polynomial never extrapolates
  Scalar position_max_m;
  Scalar coulomb_velocity_m_per_s;
};

/// One sample: the fields an exoskeleton or bench provides (NaN = not available).
template <typename Scalar>
struct Sample {
  Scalar x_r, xd_r, xdd_r, f_r, x_h, xd_h, xdd_h;
};

/// The regression's basis phi(sample) (host calibration and the filter share it).
template <typename Scalar>
void regression_basis(const Sample<Scalar>& s, const Regression<Scalar>& r, Scalar (&phi)[kRegressionTerms]) {
  const Scalar x = s.x_r < r.position_min_m ? r.position_min_m : (s.x_r > r.position_max_m ? r.position_max_m : s.x_r);
  const Scalar p = (x - r.position_mean_m) / r.position_scale_m;
  phi[kTermFr] = s.f_r;
  phi[kTermXddR] = s.xdd_r;
  phi[kTermXdR] = s.xd_r;
  phi[kTermCoulomb] = portable_tanh(s.xd_r / r.coulomb_velocity_m_per_s);
  phi[kTermOne] = Scalar(1);
  phi[kTermP] = p;
  phi[kTermP2] = p * p;
  phi[kTermP3] = p * p * p;
  phi[kTermXdH] = s.xd_h;
  phi[kTermXddH] = s.xdd_h;
  phi[kTermDeflection] = s.x_r - s.x_h;
}

template <typename Scalar>
struct Output {
  Scalar f_i, fd_i, var_f_i;
  Eigen::Matrix<Scalar, kStateSize, 1> state;
  Eigen::Matrix<Scalar, kStateSize, 1> var_state;
  Scalar nis;
  int nis_dof;
  bool rejected;  ///< a non-finite or implausible value was dropped
  bool gated;     ///< the NIS gate rejected the update
};

/// A tare: during a short rest at the start of a session the force offset between sessions
/// (sensor drift, a re-donned strap) becomes observable, because f_i at rest is assumed to be
/// what the calibration's load cell read at rest. The correction is added to the estimate.
template <typename Scalar>
struct TareConfig {
  bool reference_known;                    ///< the calibration saw a rest period (rest_force_n is valid)
  Scalar rest_force_n;                     ///< f_i the calibration's load cell read at rest, N
  Scalar offset_std_n;                     ///< std of the session offset left after a tare, N
  Scalar velocity_tolerance_m_per_s;       ///< at rest: |xd_r|, |xd_h| below this
  Scalar acceleration_tolerance_m_per_s2;  ///< ... and |xdd_r|, |xdd_h| below this
  Scalar max_correction_n;                 ///< a larger correction is refused (kImplausible)
  int64_t ramp_samples;                    ///< a new correction fades in over this many samples (no step)
  Scalar offset_dof;                       ///< sessions offset_std_n was measured over (OffsetTracking; 0: Gaussian)
};

enum class TareStatus : int {
  kNone = 0,     ///< no tare asked for: the calibration's offset holds
  kRunning,      ///< averaging the estimate over the rest samples
  kDone,         ///< the correction is applied
  kMoved,        ///< the robot or human moved during the tare: no new correction (an earlier one holds)
  kNoReference,  ///< the calibration had no rest period to tare against
  kImplausible,  ///< the correction exceeded max_correction_n: refused
  kCancelled,    ///< cancelled (cancel_tare()), or not complete within twice its samples: no new correction
};

/// Offset tracking: the force offset between sessions (a drifting f_r sensor, a re-donned
/// strap) is not observable from the robot's signals at any instant, but over a session the
/// interaction force averages to about what it averaged to in the calibration (the wearer does
/// not lean on the robot for minutes; a transparent robot drives f_i towards zero). The
/// tracker is the Bayesian mean of r = estimate - mean_n over the session: the prior is the
/// offset's std (session_offset_std_n, or the tare's after a tare), and the mean of r over W
/// seconds is a measurement of variance noise_n2_s / W + noise_n2_s2 / W^2, the variance of a
/// W-second mean of the calibration's own f_i (`lucid calibrate` fits both terms to batch means:
/// the first is what a white force would give, the second what a force whose integral stays
/// bounded gives, as a wearer's moving back and forth does). Older seconds are forgotten with a
/// time constant (forget_s), so a drift is followed and a long push is absorbed only in part
/// (docs/design.md).
/// Output only: the filter's state is not changed. Forgetting is applied as
/// W += dt - loss W (loss = 1 - exp(-dt/forget_s), computed in double: accurate in float too).
///
/// The prior's std comes from a few sessions (`lucid calibrate` leaves one file out of a handful),
/// so it is uncertain itself: with its dof (the number of sessions, > 0) the prior is a Student t
/// of that dof and scale, the predictive of a new session's offset given those sessions. As a
/// scale mixture of Gaussians N(0, std^2 / tau) it is tracked by one variational step per sample,
/// tau = (dof + 1) / (dof + (m^2 + v) / std^2) with m, v the offset's posterior mean and variance:
/// tau is 1 at the start (the band is std, as with a Gaussian prior), grows above 1 while the
/// evidence agrees with the prior, and falls towards 0 when it accumulates against it, so an
/// offset far outside the sessions seen is learnt from the session itself instead of being held
/// to the prior's few-session std. dof = 0: the Gaussian prior N(0, std^2) (tau stays 1).
template <typename Scalar>
struct OffsetTracking {
  bool enabled;
  Scalar mean_n;       ///< mean of f_i over the calibration, N
  Scalar noise_n2_s;   ///< the 1/W term of the variance of a W-second mean of f_i, N^2 s (>= 0)
  Scalar noise_n2_s2;  ///< its 1/W^2 term, N^2 s^2 (>= 0; noise_n2_s + noise_n2_s2 > 0)
  Scalar max_n;        ///< the offset taken off is clamped to +-max_n: more is not a sensor's drift, N
  Scalar loss;         ///< 1 - exp(-dt / forget_s): the share of the weight forgotten per sample
  Scalar dt_s;         ///< the sample period the weight counts in, s
};

/// What the offset tracker holds (OffsetTracking); survives a restart of the filter.
template <typename Scalar>
struct OffsetState {
  Scalar weight_s = Scalar(0);     ///< W: seconds of estimate behind the mean (after forgetting)
  Scalar mean_n = Scalar(0);       ///< their weighted mean of r = estimate - OffsetTracking::mean_n, N
  Scalar prior_scale = Scalar(1);  ///< tau: the prior's variance is std^2 / tau (1 for a Gaussian prior)
  Scalar precision = Scalar(0);    ///< offset_evidence_precision of weight_s, N^-2: kept so a step divides once
};

/// The precision of the mean of r over W seconds, 1 / (noise / W + noise2 / W^2), N^-2 (0 at W = 0).
template <typename Scalar>
[[nodiscard]] Scalar offset_evidence_precision(const OffsetTracking<Scalar>& t, const OffsetState<Scalar>& o) {
  const Scalar w = o.weight_s;
  const Scalar denominator = t.noise_n2_s * w + t.noise_n2_s2;
  return denominator > Scalar(0) ? w * w / denominator : Scalar(0);
}

/// The tracked offset's posterior mean (uncapped), N: the prior N(0, std^2 / tau) times the
/// evidence N(mean; offset, 1 / p), p = o.precision (offset_evidence_precision).
template <typename Scalar>
[[nodiscard]] Scalar offset_posterior_mean(const OffsetState<Scalar>& o, Scalar std) {
  const Scalar gain = std * std / o.prior_scale * o.precision;
  return o.mean_n * gain / (Scalar(1) + gain);
}

/// The offset taken off the estimate: the posterior mean clamped to +-t.max_n, N.
template <typename Scalar>
[[nodiscard]] Scalar offset_taken(const OffsetTracking<Scalar>& t, const OffsetState<Scalar>& o, Scalar std) {
  const Scalar offset = offset_posterior_mean(o, std);
  return offset > t.max_n ? t.max_n : (offset < -t.max_n ? -t.max_n : offset);
}

/// The posterior's variance, N^2.
template <typename Scalar>
[[nodiscard]] Scalar offset_posterior_var(const OffsetState<Scalar>& o, Scalar std) {
  const Scalar prior_var = std * std / o.prior_scale;
  return prior_var / (Scalar(1) + prior_var * o.precision);
}

/// One sample of r (finite) into the tracker: forgetting, the weighted mean, and for a t prior
/// (dof > 0) its variational step on tau. Pure; the estimator's step and `lucid calibrate`'s
/// report (how much of a steady push is taken for an offset) both use it.
template <typename Scalar>
void offset_tracking_step(const OffsetTracking<Scalar>& t, Scalar std, Scalar dof, Scalar r, OffsetState<Scalar>& o) {
  o.weight_s += t.dt_s - t.loss * o.weight_s;
  o.mean_n += t.dt_s / o.weight_s * (r - o.mean_n);
  o.precision = offset_evidence_precision(t, o);
  if (!(dof > Scalar(0)) || !(std > Scalar(0))) return;  // a Gaussian prior: tau stays 1
  const Scalar m = offset_posterior_mean(o, std);
  o.prior_scale = (dof + Scalar(1)) / (dof + (m * m + offset_posterior_var(o, std)) / (std * std));
}

template <typename Scalar>
struct Config {
  Dynamics<Scalar> dynamics;
  Model<Scalar> model;
  Strap<Scalar> strap;
  Regression<Scalar> regression;
  Scalar initial_force_std_n;
  Scalar nis_gate_by_dof[kRowCount + 1];  ///< NIS threshold per number of rows; <= 0: no gating
  int output_lead_steps;                  ///< the robot signals lag the force: the output is predicted this far ahead
  /// The offset between sessions is not observable from the robot's signals: its variance is
  /// added to var_f_i (N) until a tare replaces it by tare.offset_std_n.
  Scalar session_offset_std_n;
  Scalar session_offset_dof;  ///< sessions session_offset_std_n was measured over (OffsetTracking; 0: Gaussian)
  /// var_f_i is the filter's own variance of f_i times this (`lucid calibrate` measures how much
  /// the filter's variance understates its error over the calibration files; 1: as the filter has
  /// it), plus the offset's.
  Scalar force_variance_scale;
  TareConfig<Scalar> tare;
  OffsetTracking<Scalar> offset;
};

/// Per-sample step. No heap, no I/O.
template <typename Scalar>
class Estimator {
 public:
  using Filter = KalmanFilter<Scalar, kStateSize, kInputSize, kRowCount>;
  explicit Estimator(const Config<Scalar>& c) : c_(c) {}

  void step(const Sample<Scalar>& s, Output<Scalar>& out) {
    out.rejected = false;
    out.gated = false;
    out.nis = Scalar(0);
    out.nis_dof = 0;
    const auto ok = [](Scalar v, Scalar lim) { return std::isfinite(v) && std::fabs(v) <= lim; };
    typename Filter::Measurement z = Filter::Measurement::Zero();
    uint32_t mask = 0;
    const auto use = [&](int row, Scalar v, Scalar lim) {
      if (std::isnan(v)) return;  // not available
      if (!ok(v, lim)) {
        out.rejected = true;
        return;
      }
      z(row) = v;
      mask |= 1U << static_cast<unsigned>(row);
    };
    use(kRowXr, s.x_r, Scalar(100));
    use(kRowXdR, s.xd_r, Scalar(20));
    use(kRowXddR, s.xdd_r, Scalar(500));
    if (c_.strap.enabled) {
      const Scalar spring = c_.strap.stiffness_n_per_m * (s.x_r - s.x_h) +
                            c_.strap.damping_n_s_per_m * (s.xd_r - s.xd_h) + c_.strap.offset_n;
      use(kRowSpring, spring, Scalar(20000));
    }
    if (c_.regression.enabled) {
      Scalar phi[kRegressionTerms];
      regression_basis(s, c_.regression, phi);
      Scalar f = Scalar(0);
      for (int j = 0; j < kRegressionTerms; ++j) {
        if (c_.regression.coefficient[j] != Scalar(0)) f += c_.regression.coefficient[j] * phi[j];
      }
      use(kRowRegression, f, Scalar(20000));  // NaN (a needed signal missing): not used
      if (c_.regression.replaces_dynamics) mask &= ~(1U << static_cast<unsigned>(kRowXddR));
    }
    Scalar f_r = s.f_r;
    if (!ok(f_r, Scalar(20000))) {
      out.rejected = true;
      f_r = last_f_r_;
      mask = 0;
    }
    last_f_r_ = f_r;
    last_u_ready_ = true;
    const Scalar v_for_coulomb = initialised_ ? filter_.state()(kXdR) : (std::isfinite(s.xd_r) ? s.xd_r : Scalar(0));
    typename Filter::Input u;
    u(kInFr) = f_r;
    u(kInCoulomb) = coulomb_direction(v_for_coulomb, c_.dynamics);
    u(kInOne) = Scalar(1);
    if (!initialised_) {
      if ((mask & (1U << kRowXr)) == 0U) {
        write(out);
        return;
      }
      typename Filter::State x0 = Filter::State::Zero();
      x0(kXr) = z(kRowXr);
      x0(kXdR) = (mask & (1U << kRowXdR)) ? z(kRowXdR) : Scalar(0);
      typename Filter::Covariance p0 = Filter::Covariance::Zero();
      p0(kXr, kXr) = c_.model.r(kRowXr, kRowXr);
      p0(kXdR, kXdR) = Scalar(0.01);
      p0(kFi, kFi) = c_.initial_force_std_n * c_.initial_force_std_n;
      p0(kFdI, kFdI) = Scalar(100) * c_.initial_force_std_n * c_.initial_force_std_n;
      filter_.reset(x0, p0);
      initialised_ = true;
    } else {
      filter_.predict(c_.model, u);
    }
    int rows = 0;
    for (uint32_t m = mask; m != 0U; m >>= 1U) rows += static_cast<int>(m & 1U);
    const auto r = filter_.update(c_.model, z, u, mask, c_.nis_gate_by_dof[rows]);
    out.nis = r.nis;
    out.nis_dof = r.dof;
    out.gated = r.status == UpdateStatus::kGated;
    if (!filter_.healthy(Scalar(1e12))) initialised_ = false;  // restart on the next sample
    last_u_ = u;
    if (tare_.status == TareStatus::kRunning) tare_step(s);
    if (c_.offset.enabled && initialised_ && mask != 0U) track_offset();
    write(out);
    if (tare_.applied && tare_.ramped < c_.tare.ramp_samples) ++tare_.ramped;
  }

  [[nodiscard]] bool initialised() const { return initialised_; }

  /// What a tare has done; survives a restart of the filter (restore_tare).
  struct TareState {
    TareStatus status = TareStatus::kNone;
    bool applied = false;             ///< a tare succeeded: correction_n holds (also while a new one runs)
    Scalar correction_n = Scalar(0);  ///< added to the estimate while applied, N
    int64_t samples = 0;              ///< samples asked for
    int64_t counted = 0;              ///< rest samples averaged so far
    Scalar mean_n = Scalar(0);        ///< their running mean (no large sum: float on the MCU)
    Scalar attempted_n = Scalar(0);   ///< the correction the last finished tare computed (also if refused), N
    Scalar previous_n = Scalar(0);    ///< the correction before it (0: none), faded out over the ramp
    int64_t ramped = 0;               ///< samples of the ramp done
    int64_t steps = 0;                ///< samples since the tare began (counted or not)
  };

  /// Starts a tare over the next `samples` samples (the robot and human must stay at rest; a
  /// sample without a finite xd_r or before the filter started is not counted). A tare replaces
  /// an earlier one; its correction applies from the sample it completes on. Returns the new
  /// status: kRunning, or kNoReference (also for samples < 1).
  TareStatus begin_tare(int64_t samples) {
    if (!c_.tare.reference_known || samples < 1) {
      tare_.status = TareStatus::kNoReference;
      return tare_.status;
    }
    // An earlier correction (and its ramp) holds until the new one is done.
    tare_.status = TareStatus::kRunning;
    tare_.samples = samples;
    tare_.counted = 0;
    tare_.steps = 0;
    tare_.mean_n = Scalar(0);
    return tare_.status;
  }
  /// Ends a running tare without a new correction (kCancelled); an earlier one holds.
  void cancel_tare() {
    if (tare_.status == TareStatus::kRunning) tare_.status = TareStatus::kCancelled;
  }
  [[nodiscard]] const TareState& tare() const { return tare_; }
  void restore_tare(const TareState& t) { tare_ = t; }

  using OffsetState = agnostic::OffsetState<Scalar>;
  [[nodiscard]] const OffsetState& offset() const { return offset_; }
  void restore_offset(const OffsetState& o) { offset_ = o; }
  /// The offset subtracted from the estimate now (0 without tracking), N.
  [[nodiscard]] Scalar tracked_offset_n() const {
    const Scalar std = offset_prior_std();
    if (!c_.offset.enabled || !(std > Scalar(0))) return Scalar(0);
    return offset_taken(c_.offset, offset_, std);
  }

 private:
  [[nodiscard]] bool at_rest(const Sample<Scalar>& s) const {
    const auto still = [](Scalar v, Scalar tol) { return std::isnan(v) || std::fabs(v) <= tol; };
    const Scalar v_tol = c_.tare.velocity_tolerance_m_per_s, a_tol = c_.tare.acceleration_tolerance_m_per_s2;
    return still(s.xd_r, v_tol) && still(s.xd_h, v_tol) && still(s.xdd_r, a_tol) && still(s.xdd_h, a_tol);
  }

  void tare_step(const Sample<Scalar>& s) {
    if (++tare_.steps > 2 * tare_.samples) {  // too few valid samples: it would end at any time later
      tare_.status = TareStatus::kCancelled;
      return;
    }
    if (!std::isfinite(s.xd_r) || !initialised_) return;  // rest cannot be checked, or nothing to average
    if (!at_rest(s)) {
      tare_.status = TareStatus::kMoved;
      return;
    }
    ++tare_.counted;
    tare_.mean_n += (filter_.state()(kFi) - tare_.mean_n) / static_cast<Scalar>(tare_.counted);
    if (tare_.counted < tare_.samples) return;
    const Scalar correction = c_.tare.rest_force_n - tare_.mean_n;
    tare_.attempted_n = correction;
    if (!(std::fabs(correction) <= c_.tare.max_correction_n)) {
      tare_.status = TareStatus::kImplausible;
      return;
    }
    tare_.previous_n = output_correction() - tracked_offset_n();  // what is on the output now
    tare_.ramped = 0;
    tare_.status = TareStatus::kDone;
    tare_.applied = true;
    tare_.correction_n = correction;
    offset_ = OffsetState{};  // the tare measured the offset: the tracker starts again from its prior
  }

  /// The prior std of the offset the tracker estimates: the session's, or the tare's after one.
  [[nodiscard]] Scalar offset_prior_std() const {
    return tare_.applied ? c_.tare.offset_std_n : c_.session_offset_std_n;
  }
  [[nodiscard]] Scalar offset_prior_dof() const { return tare_.applied ? c_.tare.offset_dof : c_.session_offset_dof; }

  void track_offset() {
    const Scalar r = filter_.state()(kFi) + output_correction() - c_.offset.mean_n;
    if (!std::isfinite(r)) return;
    offset_tracking_step(c_.offset, offset_prior_std(), offset_prior_dof(), r, offset_);
  }

  /// The correction on the output now: the new one fades in linearly over ramp_samples.
  [[nodiscard]] Scalar output_correction() const {
    if (!tare_.applied) return Scalar(0);
    if (tare_.ramped >= c_.tare.ramp_samples) return tare_.correction_n;
    const Scalar w = static_cast<Scalar>(tare_.ramped) / static_cast<Scalar>(c_.tare.ramp_samples);
    return tare_.previous_n + w * (tare_.correction_n - tare_.previous_n);
  }

  void write(Output<Scalar>& out) const {
    typename Filter::State x = filter_.state();
    if (last_u_ready_) {
      for (int i = 0; i < c_.output_lead_steps; ++i) x = c_.model.a * x + c_.model.b * last_u_;
    }
    x(kFi) += output_correction() - tracked_offset_n();
    out.state = x;
    out.var_state = filter_.covariance().diagonal();
    // While a correction fades in, the larger of the two stds: the estimate is between them.
    const bool ramping = tare_.applied && tare_.ramped < c_.tare.ramp_samples;
    const Scalar tared_std =
        ramping && c_.session_offset_std_n > c_.tare.offset_std_n ? c_.session_offset_std_n : c_.tare.offset_std_n;
    const Scalar offset_std = tare_.applied ? tared_std : c_.session_offset_std_n;
    Scalar offset_var = offset_std * offset_std;
    if (c_.offset.enabled) offset_var = offset_posterior_var(offset_, offset_std);
    out.var_state(kFi) = c_.force_variance_scale * out.var_state(kFi) + offset_var;
    out.f_i = out.state(kFi);
    out.fd_i = out.state(kFdI);
    out.var_f_i = out.var_state(kFi);
  }
  Config<Scalar> c_;
  Filter filter_;
  bool initialised_ = false;
  Scalar last_f_r_ = Scalar(0);
  typename Filter::Input last_u_ = Filter::Input::Zero();
  bool last_u_ready_ = false;
  TareState tare_{};
  OffsetState offset_{};
};

}  // namespace lucid::estimator::agnostic
