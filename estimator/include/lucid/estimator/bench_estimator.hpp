// SPDX-License-Identifier: MIT
#pragma once
// One estimator step per sensor sample for the bench model: chooses the measurement rows from
// the sample's valid/fresh bits and the configured set, rejects NaN/Inf/out-of-range values,
// initialises from the first position sample, predicts with the sample's actuator force and
// updates (Joseph form), detects divergence and resets within one sample. No heap, no I/O.

#include <cmath>
#include <cstdint>

#include "lucid/core/sensor_bits.hpp"
#include "lucid/estimator/bench_model.hpp"
#include "lucid/estimator/covariance_schedule.hpp"
#include "lucid/estimator/kalman_filter.hpp"

namespace lucid::estimator::bench {

/// One sample as the core sees it (the fields of sensor_sample_t).
template <typename Scalar>
struct Sample {
  Scalar x_r, xd_r, xdd_r, f_r, x_h, xd_h, xdd_h, f_i;
  uint32_t valid;  ///< sensor_bit::*
  uint32_t fresh;  ///< sensor_bit::*
};

template <typename Scalar>
struct Output {
  Scalar f_i, fd_i, f_h, var_f_i;
  Scalar xd_r, xdd_r, xd_h, xdd_h;
  Eigen::Matrix<Scalar, kStateSize, 1> state;
  Eigen::Matrix<Scalar, kStateSize, 1> var_state;
  Scalar nis;
  int nis_dof;
  uint32_t status;  ///< estimate_status::*
};

/// Plausibility limits: a value outside is rejected like a NaN.
template <typename Scalar>
struct Limits {
  Scalar position_m = Scalar(100);
  Scalar velocity_m_per_s = Scalar(20);
  Scalar acceleration_m_per_s2 = Scalar(500);
  Scalar force_n = Scalar(20000);
  Scalar max_variance = Scalar(1e12);  ///< any state variance above: diverged
};

/// The rows a sample provides: valid, fresh, wanted by `use_bits`, finite and plausible, in
/// the order of Row; z(j) = 0 for the others. A non-finite or implausible wanted value sets
/// kRejectedSample. `f_r` gets the model input: 0 when no actuator force is fitted, and when it
/// is implausible the previous one with no rows at all (the sample cannot be used).
/// Shared by every two-mass filter (z may have extra rows after kRowCount: left untouched).
template <typename Scalar, int NZ>
[[nodiscard]] uint32_t select_rows(const Sample<Scalar>& s, uint32_t use_bits, const Limits<Scalar>& lim,
                                   Scalar previous_f_r, Eigen::Matrix<Scalar, NZ, 1>& z, Scalar& f_r,
                                   uint32_t& status) {
  static_assert(NZ >= kRowCount, "the bench rows come first");
  const auto plausible = [](Scalar v, Scalar limit) { return std::isfinite(v) && std::fabs(v) <= limit; };
  const Scalar z_values[kRowCount] = {s.x_r, s.xd_r, s.xdd_r, s.x_h, s.xd_h, s.xdd_h, s.f_i};
  const Scalar row_limit[kRowCount] = {lim.position_m, lim.velocity_m_per_s, lim.acceleration_m_per_s2,
                                       lim.position_m, lim.velocity_m_per_s, lim.acceleration_m_per_s2,
                                       lim.force_n};
  constexpr uint32_t kRowBit[kRowCount] = {sensor_bit::kXr,  sensor_bit::kXdR,  sensor_bit::kXddR, sensor_bit::kXh,
                                           sensor_bit::kXdH, sensor_bit::kXddH, sensor_bit::kFi};
  uint32_t mask = 0;
  const uint32_t wanted = s.valid & s.fresh & use_bits;
  for (int j = 0; j < kRowCount; ++j) {
    z(j) = Scalar(0);
    if ((wanted & kRowBit[j]) == 0U) continue;
    if (!plausible(z_values[j], row_limit[j])) {
      status |= estimate_status::kRejectedSample;
      continue;
    }
    z(j) = z_values[j];
    mask |= 1U << static_cast<unsigned>(j);
  }
  f_r = s.f_r;
  if ((s.valid & sensor_bit::kFr) == 0U) {
    f_r = Scalar(0);
  } else if (!plausible(f_r, lim.force_n)) {
    status |= estimate_status::kRejectedSample;
    f_r = previous_f_r;
    mask = 0;
  }
  return mask;
}

/// Longest known per-row delay the core compensates, ticks.
constexpr int kMaxRowDelay = 64;

template <typename Scalar>
struct Config {
  Physical<Scalar> physical;
  Model<Scalar> model;
  /// Known extra delay of each row, ticks (0: none). A row d ticks late measures the state of
  /// then: z_j = C_j x_{k-d} + D_j u_{k-d}, and x_{k-d} = A^-d x_k - sum_{i<d} A^-(d-i) B u_{k-i}.
  /// The core keeps the inputs of the last kMaxRowDelay ticks; the host precomputes the rest.
  int row_delay_ticks[kRowCount];
  Eigen::Matrix<Scalar, kRowCount, kStateSize> delayed_c;           ///< C_j A^-d_j (= C_j when d_j = 0)
  Eigen::Matrix<Scalar, kRowCount, kMaxRowDelay + 1> history_gain;  ///< coefficient of u_{k-i}, i = 0..d_j
  uint32_t use_bits;                                                ///< sensor_bit::* the filter may use
  Scalar initial_position_std_m;                                    ///< P0 for unmeasured positions
  Scalar initial_velocity_std_m_per_s;                              ///< P0 for velocities
  Scalar initial_force_std_n;                                       ///< P0 for f_h
  Scalar nis_gate_by_dof[kRowCount + 1];  ///< NIS threshold per number of rows; <= 0: no gating
  int max_prediction_ticks;               ///< a gap longer than this restarts the filter
  int output_lead_ticks;                  ///< known measurement delay: the output is predicted this far ahead
  Limits<Scalar> limits;
  /// Take the covariance from a CovarianceSchedule once the sensor schedule has made it periodic
  /// (the board: a fraction of the instructions; the same estimate within its tolerance). The
  /// host computes it every tick (false), as the reference.
  bool reuse_covariance;
};

template <typename Scalar>
class Estimator {
 public:
  using Filter = KalmanFilter<Scalar, kStateSize, kInputSize, kRowCount>;

  explicit Estimator(const Config<Scalar>& config) : config_(config) {
    fi_row_ = interaction_row(config_.physical);
    delayed_ = false;
    for (int j = 0; j < kRowCount; ++j) {
      delayed_ = delayed_ || config_.row_delay_ticks[j] > 0;
      if (config_.model.r(j, j) > Scalar(0)) positive_noise_rows_ |= 1U << static_cast<unsigned>(j);
    }
    for (auto& u : history_) u = Scalar(0);
  }

  [[nodiscard]] bool initialised() const { return initialised_; }
  [[nodiscard]] const Filter& filter() const { return filter_; }
  [[nodiscard]] int64_t resets() const { return resets_; }
  /// Ticks whose covariance came from the schedule (Config::reuse_covariance).
  [[nodiscard]] int64_t reused_covariance_ticks() const { return reused_; }
  [[nodiscard]] const CovarianceSchedule<Scalar, kStateSize>& schedule() const { return schedule_; }

  /// Processes one sample taken `elapsed_ticks` ticks after the previous one (1 normally;
  /// more after lost samples: the filter predicts over the gap). `out` is always fully written.
  void step(const Sample<Scalar>& s, Output<Scalar>& out, int64_t elapsed_ticks = 1) {
    out.status = 0;
    out.nis = Scalar(0);
    out.nis_dof = 0;
    typename Filter::Measurement z;
    Scalar f_r = Scalar(0);
    const uint32_t mask = select_rows(s, config_.use_bits, config_.limits, last_f_r_, z, f_r, out.status);
    last_f_r_ = f_r;
    typename Filter::Input u;
    u(0) = f_r;

    if (!initialised_) {
      if (!try_initialise(z, mask)) {
        out.status |= estimate_status::kNotInitialised;
        write_output(u, out);
        return;
      }
    } else if (elapsed_ticks > config_.max_prediction_ticks || elapsed_ticks < 1) {
      // Too long without data to trust a prediction: restart from this sample.
      out.status |= estimate_status::kStaleInput;
      ++resets_;
      initialised_ = false;
      if (!try_initialise(z, mask)) out.status |= estimate_status::kNotInitialised;
    } else {
      for (int64_t i = 1; i < elapsed_ticks; ++i) {
        filter_.predict(config_.model, u);
        remember(u(0));
        schedule_.advance(0U);
      }
      int rows = 0;
      for (uint32_t m = mask; m != 0U; m >>= 1U) rows += static_cast<int>(m & 1U);
      const Scalar gate = config_.nis_gate_by_dof[rows];
      const ScheduleKey key = schedule_.key(mask);
      const typename Filter::Covariance* known = nullptr;
      if (config_.reuse_covariance && (mask & ~positive_noise_rows_) == 0U && config_.model.rows.known &&
          config_.model.rows.uncorrelated(mask)) {
        known = schedule_.confirmed(key);
      }
      UpdateResult r;
      if (known != nullptr) {
        filter_.predict_state(config_.model, u);
        remember(u(0));
        r = filter_.update_known_posterior(innovation(z, u, mask), measurement_matrix(), config_.model.r, mask, *known,
                                           gate);
        if (r.status == UpdateStatus::kGated) {
          filter_.predict_covariance(config_.model);  // the prior: no update this tick
        } else {
          ++reused_;
        }
      } else {
        filter_.predict(config_.model, u);
        remember(u(0));
        r = filter_.update_innovation(innovation(z, u, mask), measurement_matrix(), config_.model.r, config_.model.rows,
                                      mask, gate);
      }
      // The schedule learns only a covariance that passed the full check, so one taken from it
      // is healthy (the same matrix): such a tick checks only the state.
      const bool scheduled_covariance =
          known != nullptr && (r.status == UpdateStatus::kUpdated || r.status == UpdateStatus::kNoMeasurement);
      const bool healthy =
          scheduled_covariance ? filter_.state().allFinite() : filter_.healthy(config_.limits.max_variance);
      // The rows this tick really used: a gated sample updates nothing.
      const uint32_t applied = r.status == UpdateStatus::kUpdated ? mask : 0U;
      if (config_.reuse_covariance && known == nullptr && r.status != UpdateStatus::kNotPositive && healthy) {
        schedule_.learn(applied == mask ? key : schedule_.key(applied), filter_.covariance());
      }
      schedule_.advance(applied);
      out.nis = r.nis;
      out.nis_dof = r.dof;
      if (r.status == UpdateStatus::kGated) out.status |= estimate_status::kGatedOutlier;
      if (r.status == UpdateStatus::kNotPositive || !healthy) {
        // Bounded reset: restart from this sample's measurements (or wait for the next one).
        out.status |= estimate_status::kDiverged;
        ++resets_;
        initialised_ = false;
        if (!try_initialise(z, mask)) out.status |= estimate_status::kNotInitialised;
      }
    }
    write_output(u, out);
  }

 private:
  using UpdateResult = typename Filter::UpdateResult;

  static bool plausible(Scalar v, Scalar limit) { return std::isfinite(v) && std::fabs(v) <= limit; }

  /// ν = z - C x - D u on the rows in `mask` (the others 0: no update reads them), or with
  /// delayed rows: each predicted from the state of d ticks ago, mapped to now.
  [[nodiscard]] typename Filter::Measurement innovation(const typename Filter::Measurement& z,
                                                        const typename Filter::Input& u, uint32_t mask) const {
    if (!delayed_) {
      // Row by row, each as the dense product computes it (the same rounding): the board's tick
      // mostly uses 4 of the 7 rows.
      typename Filter::Measurement nu = Filter::Measurement::Zero();
      for (uint32_t rest = mask; rest != 0U; rest &= rest - 1U) {
        const int j = __builtin_ctz(rest);
        nu(j) = z(j) - config_.model.c.row(j).dot(filter_.state().transpose()) - config_.model.d.row(j).dot(u);
      }
      return nu;
    }
    typename Filter::Measurement predicted = config_.delayed_c * filter_.state();
    for (int j = 0; j < kRowCount; ++j) {
      for (int i = 0; i <= config_.row_delay_ticks[j]; ++i) predicted(j) += config_.history_gain(j, i) * input_ago(i);
    }
    return z - predicted;
  }
  [[nodiscard]] const Eigen::Matrix<Scalar, kRowCount, kStateSize>& measurement_matrix() const {
    return delayed_ ? config_.delayed_c : config_.model.c;
  }

  /// The input of the tick just predicted, for the delayed rows.
  void remember(Scalar f_r) {
    head_ = (head_ + 1) % (kMaxRowDelay + 1);
    history_[head_] = f_r;
  }
  /// u_{k-i}: the input i ticks before the current one.
  [[nodiscard]] Scalar input_ago(int i) const { return history_[(head_ + kMaxRowDelay + 1 - i) % (kMaxRowDelay + 1)]; }

  bool try_initialise(const typename Filter::Measurement& z, uint32_t mask) {
    const auto has = [mask](int row) { return ((mask >> static_cast<unsigned>(row)) & 1U) != 0U; };
    if (!has(kRowXr)) return false;
    typename Filter::State x0 = Filter::State::Zero();
    typename Filter::Covariance p0 = Filter::Covariance::Zero();
    const Scalar pos_var = config_.model.r(kRowXr, kRowXr);
    const Scalar vel_var = config_.initial_velocity_std_m_per_s * config_.initial_velocity_std_m_per_s;
    const Scalar unknown_pos_var = config_.initial_position_std_m * config_.initial_position_std_m;
    x0(kXr) = z(kRowXr);
    p0(kXr, kXr) = pos_var;
    x0(kXdR) = has(kRowXdR) ? z(kRowXdR) : Scalar(0);
    p0(kXdR, kXdR) = has(kRowXdR) ? config_.model.r(kRowXdR, kRowXdR) : vel_var;
    if (has(kRowXh)) {
      x0(kXh) = z(kRowXh);
      p0(kXh, kXh) = config_.model.r(kRowXh, kRowXh);
    } else if (has(kRowFi)) {
      x0(kXh) = z(kRowXr) - z(kRowFi) / config_.physical.stiffness_n_per_m;
      p0(kXh, kXh) = unknown_pos_var;
    } else {
      x0(kXh) = z(kRowXr);  // no information: assume an unloaded strap
      p0(kXh, kXh) = unknown_pos_var;
    }
    x0(kXdH) = has(kRowXdH) ? z(kRowXdH) : x0(kXdR);
    p0(kXdH, kXdH) = has(kRowXdH) ? config_.model.r(kRowXdH, kRowXdH) : vel_var;
    x0(kFh) = Scalar(0);
    p0(kFh, kFh) = config_.initial_force_std_n * config_.initial_force_std_n;
    filter_.reset(x0, p0);
    schedule_.restart();                     // a new P0: no position of the schedule is known to converge yet
    for (auto& h : history_) h = last_f_r_;  // no older inputs known: assume this one
    initialised_ = true;
    return true;
  }

  void write_output(const typename Filter::Input& u, Output<Scalar>& out) const {
    // Measurements arrive output_lead_ticks late: the filter state refers to then; the output
    // is predicted to now with the latest input (the filter itself stays consistent).
    typename Filter::State x = filter_.state();
    for (int i = 0; i < config_.output_lead_ticks; ++i) x = config_.model.a * x + config_.model.b * u;
    const auto& p = filter_.covariance();
    const auto& phys = config_.physical;
    out.state = x;
    out.var_state = p.diagonal();
    out.f_i = fi_row_.dot(x.transpose());
    out.var_f_i = (fi_row_ * p * fi_row_.transpose())(0, 0);
    out.f_h = x(kFh);
    out.xd_r = x(kXdR);
    out.xd_h = x(kXdH);
    out.xdd_r = (u(0) - out.f_i - phys.robot_friction_n_s_per_m * x(kXdR)) / phys.robot_mass_kg;
    out.xdd_h = (x(kFh) + out.f_i) / phys.human_mass_kg;
    out.fd_i = phys.stiffness_n_per_m * (x(kXdR) - x(kXdH)) + phys.damping_n_s_per_m * (out.xdd_r - out.xdd_h);
  }

  Config<Scalar> config_;
  Filter filter_;
  Eigen::Matrix<Scalar, 1, kStateSize> fi_row_;
  bool initialised_ = false;
  Scalar last_f_r_ = Scalar(0);
  int64_t resets_ = 0;
  bool delayed_;
  uint32_t positive_noise_rows_ = 0;  ///< rows with R_jj > 0: the known-covariance update divides by it
  Scalar history_[kMaxRowDelay + 1];
  int head_ = 0;
  CovarianceSchedule<Scalar, kStateSize> schedule_;
  int64_t reused_ = 0;
};

}  // namespace lucid::estimator::bench
