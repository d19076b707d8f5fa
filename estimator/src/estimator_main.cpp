// SPDX-License-Identifier: MIT
// lucid-estimator: subscribes SENSOR, runs the bench Kalman filter on every sample, publishes
// one estimate_t per sample on ESTIMATE. Duplicated samples (lockstep retries) are answered
// with the cached estimate and do not touch the filter.

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cmath>
#include <limits>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <memory>

#include "lucid/common/bus.hpp"
#include "lucid/common/config.hpp"
#include "lucid/common/process.hpp"
#include "lucid/common/seq_tracker.hpp"
#include "lucid/estimator/agnostic_setup.hpp"
#include "lucid/estimator/bench_setup.hpp"
#include "lucid/estimator/ekf_setup.hpp"

namespace {

namespace bench = lucid::estimator::bench;
namespace agn = lucid::estimator::agnostic;
namespace ekf = lucid::estimator::ekf;

/// What the node needs of a model: one step per sample, writing the estimate's fields.
class SampleEstimator {
 public:
  virtual ~SampleEstimator() = default;
  virtual void step(const lucid::sensor_sample_t& s, int64_t elapsed_ticks, lucid::estimate_t& e) = 0;
  [[nodiscard]] virtual int64_t resets() const = 0;
  /// Forgets everything (a new sample stream started); no heap.
  virtual void restart() = 0;
};

template <typename Vector>
void write_state(const Vector& state, const Vector& var, int n, lucid::estimate_t& e) {
  e.state_len = static_cast<int8_t>(n);
  for (int i = 0; i < 12; ++i) {
    e.state[i] = i < n ? state(i) : 0.0;
    e.var_state[i] = i < n ? var(i) : 0.0;
  }
}

class BenchAdapter final : public SampleEstimator {
 public:
  explicit BenchAdapter(const lucid::SystemConfig& c) : config_(lucid::estimator::bench_config(c)), est_(config_) {}
  void restart() override { est_ = bench::Estimator<double>(config_); }
  void step(const lucid::sensor_sample_t& s, int64_t elapsed_ticks, lucid::estimate_t& e) override {
    const bench::Sample<double> in{s.x_r,
                                   s.xd_r,
                                   s.xdd_r,
                                   s.f_r,
                                   s.x_h,
                                   s.xd_h,
                                   s.xdd_h,
                                   s.f_i,
                                   static_cast<uint32_t>(s.valid),
                                   static_cast<uint32_t>(s.fresh)};
    bench::Output<double> out{};
    est_.step(in, out, elapsed_ticks);
    e.f_i = out.f_i;
    e.fd_i = out.fd_i;
    e.f_h = out.f_h;
    e.var_f_i = out.var_f_i;
    e.xd_r = out.xd_r;
    e.xdd_r = out.xdd_r;
    e.xd_h = out.xd_h;
    e.xdd_h = out.xdd_h;
    e.model = lucid::estimate_t::MODEL_BENCH_RANDOM_WALK;
    write_state(out.state, out.var_state, bench::kStateSize, e);
    e.nis = out.nis;
    e.nis_dof = static_cast<int8_t>(out.nis_dof);
    e.status = static_cast<int32_t>(out.status);
  }
  [[nodiscard]] int64_t resets() const override { return est_.resets(); }

 private:
  bench::Config<double> config_;
  bench::Estimator<double> est_;
};

class AgnosticAdapter final : public SampleEstimator {
 public:
  explicit AgnosticAdapter(const lucid::SystemConfig& c)
      : cfg_(lucid::estimator::agnostic_config(c, 1.0 / c.loop.rate_hz)), est_(cfg_) {}
  void step(const lucid::sensor_sample_t& s, int64_t /*elapsed_ticks*/, lucid::estimate_t& e) override {
    const double nan = std::nan("");
    const auto usable = [&](int32_t bit, double v) { return (s.valid & s.fresh & bit) ? v : nan; };
    const agn::Sample<double> in{
        usable(lucid::sensor_sample_t::X_R, s.x_r),     usable(lucid::sensor_sample_t::XD_R, s.xd_r),
        usable(lucid::sensor_sample_t::XDD_R, s.xdd_r), (s.valid & lucid::sensor_sample_t::F_R) ? s.f_r : 0.0,
        usable(lucid::sensor_sample_t::X_H, s.x_h),     usable(lucid::sensor_sample_t::XD_H, s.xd_h)};
    agn::Output<double> out{};
    est_.step(in, out);
    e.f_i = out.f_i;
    e.fd_i = out.fd_i;
    e.f_h = nan;
    e.var_f_i = out.var_f_i;
    e.xd_r = out.state(agn::kXdR);
    e.xdd_r = nan;
    e.xd_h = nan;
    e.xdd_h = nan;
    e.model = lucid::estimate_t::MODEL_AGNOSTIC;
    write_state(out.state, out.var_state, agn::kStateSize, e);
    e.nis = out.nis;
    e.nis_dof = static_cast<int8_t>(out.nis_dof);
    e.status = (out.rejected ? lucid::estimate_t::STATUS_REJECTED_SAMPLE : 0) |
               (est_.initialised() ? 0 : lucid::estimate_t::STATUS_NOT_INITIALISED);
  }
  [[nodiscard]] int64_t resets() const override { return 0; }
  void restart() override { est_ = agn::Estimator<double>(cfg_); }

 private:
  agn::Config<double> cfg_;
  agn::Estimator<double> est_;
};

class EkfAdapter final : public SampleEstimator {
 public:
  explicit EkfAdapter(const lucid::SystemConfig& c) : config_(lucid::estimator::ekf_config(c)), est_(config_) {}
  void restart() override { est_ = ekf::Estimator<double>(config_); }
  void step(const lucid::sensor_sample_t& s, int64_t elapsed_ticks, lucid::estimate_t& e) override {
    const bench::Sample<double> in{s.x_r,  s.xd_r, s.xdd_r, s.f_r, s.x_h, s.xd_h, s.xdd_h,
                                   s.f_i, static_cast<uint32_t>(s.valid), static_cast<uint32_t>(s.fresh)};
    ekf::Output<double> out{};
    est_.step(in, out, elapsed_ticks);
    e.f_i = out.f_i;
    e.fd_i = out.fd_i;
    e.f_h = out.f_h;
    e.var_f_i = out.var_f_i;
    e.xd_r = out.xd_r;
    e.xdd_r = out.xdd_r;
    e.xd_h = out.xd_h;
    e.xdd_h = out.xdd_h;
    e.model = lucid::estimate_t::MODEL_EKF;
    const ekf::Estimator<double>::Vec var = est_.filter().covariance().diagonal();
    write_state(est_.filter().state(), var, ekf::kStateSize, e);
    e.nis = out.nis;
    e.nis_dof = static_cast<int8_t>(out.nis_dof);
    e.status = static_cast<int32_t>(out.status);
  }
  [[nodiscard]] int64_t resets() const override { return est_.resets(); }

 private:
  ekf::Config<double> config_;
  ekf::Estimator<double> est_;
};

std::unique_ptr<SampleEstimator> make_estimator(const lucid::SystemConfig& c) {
  if (c.estimator.model == "agnostic") return std::make_unique<AgnosticAdapter>(c);
  if (lucid::estimator::is_ekf_model(c.estimator.model)) return std::make_unique<EkfAdapter>(c);
  return std::make_unique<BenchAdapter>(c);
}

static_assert(lucid::sensor_sample_t::X_R == static_cast<int32_t>(lucid::sensor_bit::kXr) &&
                  lucid::sensor_sample_t::XD_R == static_cast<int32_t>(lucid::sensor_bit::kXdR) &&
                  lucid::sensor_sample_t::XDD_R == static_cast<int32_t>(lucid::sensor_bit::kXddR) &&
                  lucid::sensor_sample_t::F_R == static_cast<int32_t>(lucid::sensor_bit::kFr) &&
                  lucid::sensor_sample_t::X_H == static_cast<int32_t>(lucid::sensor_bit::kXh) &&
                  lucid::sensor_sample_t::XD_H == static_cast<int32_t>(lucid::sensor_bit::kXdH) &&
                  lucid::sensor_sample_t::XDD_H == static_cast<int32_t>(lucid::sensor_bit::kXddH) &&
                  lucid::sensor_sample_t::F_I == static_cast<int32_t>(lucid::sensor_bit::kFi),
              "sensor bits of the core and of sensor_sample_t differ");
static_assert(
    lucid::estimate_t::STATUS_REJECTED_SAMPLE == static_cast<int32_t>(lucid::estimate_status::kRejectedSample) &&
        lucid::estimate_t::STATUS_GATED_OUTLIER == static_cast<int32_t>(lucid::estimate_status::kGatedOutlier) &&
        lucid::estimate_t::STATUS_DIVERGED == static_cast<int32_t>(lucid::estimate_status::kDiverged) &&
        lucid::estimate_t::STATUS_STALE_INPUT == static_cast<int32_t>(lucid::estimate_status::kStaleInput) &&
        lucid::estimate_t::STATUS_NOT_INITIALISED == static_cast<int32_t>(lucid::estimate_status::kNotInitialised),
    "status bits of the core and of estimate_t differ");
static_assert(bench::kStateSize <= 12 && agn::kStateSize <= 12, "estimate_t.state holds 12 entries");

struct Stats {
  int64_t estimates = 0;
  int64_t duplicates_answered = 0;
  int64_t rejected = 0;
  int64_t resets = 0;
  int64_t stale = 0;
  int64_t stream_restarts = 0;
};

class EstimatorNode {
 public:
  EstimatorNode(const lucid::SystemConfig& config, lucid::Bus& bus, const lucid::Channels& channels)
      : bus_(bus),
        channels_(channels),
        estimator_(make_estimator(config)),
        stale_after_us_(static_cast<int64_t>(config.estimator.stale_after_s * 1e6)) {
    bus_.subscribe<lucid::sensor_sample_t>(channels_.sensor(),
                                           [this](const lucid::sensor_sample_t& s) { on_sample(s); });
  }

  [[nodiscard]] const lucid::SeqTracker& tracker() const { return tracker_; }
  [[nodiscard]] const Stats& stats() const { return stats_; }

 private:
  void on_sample(const lucid::sensor_sample_t& s) {
    if (s.seq == 0 && tracker_.started() && tracker_.last() > 0) {
      // The sample source restarted (a new plant-sim or bridge): start a new stream.
      ++stats_.stream_restarts;
      tracker_ = lucid::SeqTracker{};
      estimator_->restart();
      have_last_ = false;
      last_ = lucid::estimate_t{};
    }
    const auto seen = tracker_.observe(s.seq);
    if (seen == lucid::SeqTracker::Result::kDuplicate) {
      if (have_last_ && last_.seq == s.seq) {
        last_.utime = lucid::wall_utime();
        bus_.publish(channels_.estimate(), last_);
        ++stats_.duplicates_answered;
      }
      return;
    }
    if (seen == lucid::SeqTracker::Result::kOutOfOrder) return;  // counted by the tracker

    const int64_t elapsed = have_last_ ? s.seq - last_.seq : 1;
    const int64_t previous_sample_utime = last_.sample_utime;
    lucid::estimate_t& e = last_;
    estimator_->step(s, elapsed, e);
    if (have_last_ && s.sample_utime - previous_sample_utime > stale_after_us_) {
      e.status |= lucid::estimate_t::STATUS_STALE_INPUT;
    }
    e.sample_utime = s.sample_utime;
    e.seq = s.seq;
    e.utime = lucid::wall_utime();
    have_last_ = true;
    bus_.publish(channels_.estimate(), e);

    ++stats_.estimates;
    if (e.status & lucid::estimate_t::STATUS_REJECTED_SAMPLE) ++stats_.rejected;
    if (e.status & lucid::estimate_t::STATUS_STALE_INPUT) ++stats_.stale;
    stats_.resets = estimator_->resets();
  }

  lucid::Bus& bus_;
  lucid::Channels channels_;
  std::unique_ptr<SampleEstimator> estimator_;
  int64_t stale_after_us_;
  lucid::SeqTracker tracker_;
  lucid::estimate_t last_{};
  bool have_last_ = false;
  Stats stats_;
};

}  // namespace

int main(int argc, char** argv) {
  return lucid::run_process("lucid-estimator", [&] {
    CLI::App app{
        "lucid-estimator: Kalman filter for the human-robot interaction force.\n"
        "Subscribes SENSOR, publishes ESTIMATE (one estimate_t per sample)."};
    lucid::CommonOptions common;
    lucid::SystemConfig config;
    lucid::add_common_options(app, common);
    lucid::CliConfig cli_config(app, config, lucid::all_sections());
    lucid::parse_command_line(app, argc, argv);
    cli_config.resolve();
    lucid::setup_logging("estimator", common.log_level);
    lucid::install_stop_signals();

    lucid::Bus bus(common.lcm_url);
    const lucid::Channels channels{common.channel_prefix};
    EstimatorNode node(config, bus, channels);
    spdlog::info("model {}, K = {} N/m, m_r = {} kg, m_h = {} kg, {} Hz; {} -> {} on {}", config.estimator.model,
                 config.coupling.stiffness_n_per_m, config.robot.mass_kg, config.human.mass_kg, config.loop.rate_hz,
                 channels.sensor(), channels.estimate(), bus.url());
    while (!lucid::stop_requested()) bus.handle_for(100000);

    const auto& t = node.tracker();
    const auto& st = node.stats();
    spdlog::info(
        "stopped: {} estimates, {} samples lost (seq gaps), {} duplicates answered, {} out of order, "
        "{} rejected, {} stale, {} filter resets, {} stream restarts (seq counts are since the last), "
        "{} handler errors",
        st.estimates, t.lost(), st.duplicates_answered, t.out_of_order(), st.rejected, st.stale, st.resets,
        st.stream_restarts, bus.handler_errors());
    return 0;
  });
}
