// SPDX-License-Identifier: MIT
#include "lucid/estimator/any_estimator.hpp"

#include <cmath>

#include "lucid/estimator/agnostic_setup.hpp"
#include "lucid/estimator/bench_setup.hpp"
#include "lucid/estimator/ekf_setup.hpp"
#include "lucid/estimator/robot_force_filter.hpp"

namespace lucid::estimator {

namespace {

static_assert(bench::kStateSize <= kMaxStates && agnostic::kStateSize <= kMaxStates && ekf::kStateSize <= kMaxStates,
              "AnyOutput.state holds kMaxStates entries");

template <typename Vector>
void write_state(const Vector& state, const Vector& var, int n, AnyOutput& out) {
  out.state_len = n;
  for (int i = 0; i < kMaxStates; ++i) {
    out.state[i] = i < n ? state(i) : 0.0;
    out.var_state[i] = i < n ? var(i) : 0.0;
  }
}

class BenchAdapter final : public AnyEstimator {
 public:
  BenchAdapter(const SystemConfig& c, const EstimatorOptions& options)
      : config_(configured(c, options)), est_(config_) {}
  void restart() override { est_ = bench::Estimator<double>(config_); }
  void step(const bench::Sample<double>& s, int64_t elapsed_ticks, AnyOutput& out) override {
    bench::Output<double> o{};
    est_.step(s, o, elapsed_ticks);
    out = AnyOutput{o.f_i,  o.fd_i,  o.f_h, o.var_f_i, o.xd_r,   o.xdd_r,
                    o.xd_h, o.xdd_h, o.nis, o.nis_dof, o.status, model_code::kBenchRandomWalk,
                    0,      {},      {}};
    write_state(o.state, o.var_state, bench::kStateSize, out);
  }
  [[nodiscard]] int64_t resets() const override { return est_.resets(); }

 private:
  static bench::Config<double> configured(const SystemConfig& c, const EstimatorOptions& options) {
    bench::Config<double> out = bench_config(c);
    out.reuse_covariance = options.reuse_covariance;
    return out;
  }
  bench::Config<double> config_;
  bench::Estimator<double> est_;
};

/// agnostic::TareStatus as the interface's TareState (the same values, checked).
constexpr TareState state(agnostic::TareStatus s) { return static_cast<TareState>(static_cast<int8_t>(s)); }
static_assert(state(agnostic::TareStatus::kNone) == TareState::kNone &&
                  state(agnostic::TareStatus::kRunning) == TareState::kRunning &&
                  state(agnostic::TareStatus::kDone) == TareState::kDone &&
                  state(agnostic::TareStatus::kMoved) == TareState::kMoved &&
                  state(agnostic::TareStatus::kNoReference) == TareState::kNoReference &&
                  state(agnostic::TareStatus::kImplausible) == TareState::kImplausible &&
                  state(agnostic::TareStatus::kCancelled) == TareState::kCancelled,
              "agnostic::TareStatus and TareState differ");

class AgnosticAdapter final : public AnyEstimator {
 public:
  explicit AgnosticAdapter(const SystemConfig& c) : cfg_(agnostic_config(c, 1.0 / c.loop.rate_hz)), est_(cfg_) {}
  void step(const bench::Sample<double>& s, int64_t /*elapsed_ticks*/, AnyOutput& out) override {
    const double nan = std::nan("");
    const auto usable = [&](uint32_t bit, double v) { return (s.valid & s.fresh & bit) ? v : nan; };
    const agnostic::Sample<double> in{usable(sensor_bit::kXr, s.x_r),     usable(sensor_bit::kXdR, s.xd_r),
                                      usable(sensor_bit::kXddR, s.xdd_r), (s.valid & sensor_bit::kFr) ? s.f_r : 0.0,
                                      usable(sensor_bit::kXh, s.x_h),     usable(sensor_bit::kXdH, s.xd_h),
                                      usable(sensor_bit::kXddH, s.xdd_h)};
    agnostic::Output<double> o{};
    est_.step(in, o);
    const uint32_t status = (o.rejected ? estimate_status::kRejectedSample : 0U) |
                            (o.gated ? estimate_status::kGatedOutlier : 0U) |
                            (est_.initialised() ? 0U : estimate_status::kNotInitialised);
    out = AnyOutput{o.f_i, o.fd_i, nan,       o.var_f_i, o.state(agnostic::kXdR), nan, nan,
                    nan,   o.nis,  o.nis_dof, status,    model_code::kAgnostic,   0,   {},
                    {}};
    write_state(o.state, o.var_state, agnostic::kStateSize, out);
  }
  [[nodiscard]] int64_t resets() const override { return 0; }
  /// A new stream is the same session: a done tare and the tracked offset survive the restart;
  /// a running tare is cancelled (its mean would mix two filters, one of them still converging).
  void restart() override {
    est_.cancel_tare();
    const auto kept = est_.tare();
    const auto offset = est_.offset();
    est_ = agnostic::Estimator<double>(cfg_);
    est_.restore_tare(kept);
    est_.restore_offset(offset);
  }
  void cancel_tare() override { est_.cancel_tare(); }
  TareState begin_tare(int64_t samples) override { return state(est_.begin_tare(samples)); }
  [[nodiscard]] TareReport tare() const override {
    const auto& t = est_.tare();
    return {state(t.status), t.applied ? t.correction_n : 0.0,
            t.applied ? cfg_.tare.offset_std_n : cfg_.session_offset_std_n};
  }

 private:
  agnostic::Config<double> cfg_;
  agnostic::Estimator<double> est_;
};

class EkfAdapter final : public AnyEstimator {
 public:
  explicit EkfAdapter(const SystemConfig& c) : config_(ekf_config(c)), est_(config_) {}
  void restart() override { est_ = ekf::Estimator<double>(config_); }
  void step(const bench::Sample<double>& s, int64_t elapsed_ticks, AnyOutput& out) override {
    ekf::Output<double> o{};
    est_.step(s, o, elapsed_ticks);
    out = AnyOutput{o.f_i, o.fd_i,    o.f_h,    o.var_f_i,        o.xd_r, o.xdd_r, o.xd_h, o.xdd_h,
                    o.nis, o.nis_dof, o.status, model_code::kEkf, 0,      {},      {}};
    const ekf::Estimator<double>::Vec var = est_.filter().covariance().diagonal();
    write_state(est_.filter().state(), var, ekf::kStateSize, out);
  }
  [[nodiscard]] int64_t resets() const override { return est_.resets(); }

 private:
  ekf::Config<double> config_;
  ekf::Estimator<double> est_;
};

class RobotForceAdapter final : public AnyEstimator {
 public:
  explicit RobotForceAdapter(const SystemConfig& c)
      : model_(robot_force::discrete<double>(
            {c.robot.mass_kg, c.estimator.position_std_m, c.estimator.velocity_std_m_per_s,
             c.estimator.acceleration_std_m_per_s2, c.estimator.force_std_n, c.estimator.robot_force_unmodelled_std_n,
             c.estimator.robot_force_jerk_std, c.estimator.robot_force_rate_std},
            1.0 / c.loop.rate_hz)),
        initial_std_(c.estimator.initial_force_std_n),
        use_bits_(measurement_bits(c.estimator.measurements) | sensor_bit::kFr),
        est_(model_, initial_std_) {}
  void step(const bench::Sample<double>& s, int64_t /*elapsed_ticks*/, AnyOutput& out) override {
    const double nan = std::nan("");
    const uint32_t usable = s.valid & s.fresh & use_bits_;
    const auto pick = [&](uint32_t bit, double v) { return (usable & bit) ? v : nan; };
    robot_force::Output<double> o{};
    est_.step({pick(sensor_bit::kXr, s.x_r), pick(sensor_bit::kXdR, s.xd_r), pick(sensor_bit::kXddR, s.xdd_r),
               pick(sensor_bit::kFr, s.f_r)},
              o);
    const uint32_t status = (o.rejected ? estimate_status::kRejectedSample : 0U) |
                            (est_.initialised() ? 0U : estimate_status::kNotInitialised);
    out = AnyOutput{nan, nan, nan, nan, o.xd_r, o.xdd_r, nan, nan, o.nis, o.nis_dof, status, model_code::kRobotForce,
                    0,   {},  {}};
    const Eigen::Matrix<double, robot_force::kStateSize, 1> var = est_.filter().covariance().diagonal();
    write_state(est_.filter().state(), var, robot_force::kStateSize, out);
  }
  [[nodiscard]] int64_t resets() const override { return 0; }
  void restart() override { est_ = robot_force::Estimator<double>(model_, initial_std_); }

 private:
  robot_force::Model<double> model_;
  double initial_std_;
  uint32_t use_bits_;
  robot_force::Estimator<double> est_;
};

}  // namespace

std::unique_ptr<AnyEstimator> make_estimator(const SystemConfig& c, const EstimatorOptions& options) {
  if (c.estimator.model == "agnostic") return std::make_unique<AgnosticAdapter>(c);
  if (is_ekf_model(c.estimator.model)) return std::make_unique<EkfAdapter>(c);
  if (c.estimator.model == "robot_force") return std::make_unique<RobotForceAdapter>(c);
  return std::make_unique<BenchAdapter>(c, options);
}

}  // namespace lucid::estimator
