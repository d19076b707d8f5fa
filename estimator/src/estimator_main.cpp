// SPDX-License-Identifier: MIT
// lucid-estimator: subscribes SENSOR, runs the bench Kalman filter on every sample, publishes
// one estimate_t per sample on ESTIMATE. Duplicated samples (lockstep retries) are answered
// with the cached estimate and do not touch the filter. It follows one sample stream
// (docs/SAFETY.md): a second producer's samples, future seqs and a different sample under a
// seq already answered are refused and reported, never merged; a stream silent for
// loop.stream_timeout_s may be replaced by a new one (the filter restarts).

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
#include "lucid/common/stream_guard.hpp"
#include "lucid/estimator/any_estimator.hpp"
#include "lucid/estimator/estimate_message.hpp"

namespace {

namespace bench = lucid::estimator::bench;

using lucid::estimator::AnyEstimator;
using lucid::estimator::AnyOutput;
using lucid::estimator::core_sample;
using lucid::estimator::fill_estimate;

static_assert(lucid::estimate_t::MODEL_BENCH_RANDOM_WALK == lucid::estimator::model_code::kBenchRandomWalk &&
                  lucid::estimate_t::MODEL_AGNOSTIC == lucid::estimator::model_code::kAgnostic &&
                  lucid::estimate_t::MODEL_EKF == lucid::estimator::model_code::kEkf &&
                  lucid::estimate_t::MODEL_ROBOT_FORCE == lucid::estimator::model_code::kRobotForce &&
                  lucid::estimator::kMaxStates == 12,
              "model codes or state size of the cores and of estimate_t differ");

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

struct Stats {
  int64_t estimates = 0;
  int64_t duplicates_answered = 0;
  int64_t rejected = 0;
  int64_t resets = 0;
  int64_t stale = 0;
  int64_t stream_restarts = 0;
  int64_t refused = 0;  ///< another stream, a future seq, id 0, or a different sample under an answered seq
};

class EstimatorNode {
 public:
  EstimatorNode(const lucid::SystemConfig& config, lucid::Bus& bus, const lucid::Channels& channels)
      : bus_(bus),
        channels_(channels),
        estimator_(lucid::estimator::make_estimator(config)),
        stale_after_us_(static_cast<int64_t>(config.estimator.stale_after_s * 1e6)),
        stream_(lucid::StreamGuardConfig{config.loop.rate_hz, 50,
                                         static_cast<int64_t>(config.loop.stream_timeout_s * 1e6)}),
        source_id_(lucid::new_random_id()) {
    bus_.subscribe<lucid::sensor_sample_t>(channels_.sensor(),
                                           [this](const lucid::sensor_sample_t& s) { on_sample(s); });
  }

  [[nodiscard]] const lucid::SeqTracker& tracker() const { return stream_.tracker(); }
  [[nodiscard]] const lucid::StreamGuard& stream() const { return stream_; }
  [[nodiscard]] const Stats& stats() const { return stats_; }
  [[nodiscard]] int64_t source_id() const { return source_id_; }

  /// Warns (at most once a second) about refused samples and a silent stream. Call from the
  /// loop, not per sample.
  void report(int64_t now_us) {
    const bool silent = stream_.locked() && now_us - stream_.last_accept_us() > silent_after_us_;
    if (silent && !reported_silent_) {
      spdlog::warn("no sample of stream {} for {:.3f} s (last seq {}): the sample source is dead or stalled",
                   stream_.stream_id(), static_cast<double>(now_us - stream_.last_accept_us()) * 1e-6,
                   stream_.tracker().last());
    }
    reported_silent_ = silent;
    if (now_us - last_report_us_ < 1000000) return;
    const int64_t refused = stats_.refused + stream_.conflicts() + stream_.future_seqs() + stream_.invalid();
    if (refused != reported_refused_) {
      spdlog::warn("{} samples refused since the last report ({} from another stream, {} future seqs, {} in all)",
                   refused - reported_refused_, stream_.conflicts(), stream_.future_seqs(), refused);
      reported_refused_ = refused;
    }
    last_report_us_ = now_us;
  }

 private:
  void on_sample(const lucid::sensor_sample_t& s) {
    using V = lucid::StreamGuard::Verdict;
    const auto seen = stream_.observe(s.stream_id, s.seq, lucid::monotonic_us());
    if (seen == V::kInvalid || seen == V::kFutureSeq || seen == V::kForeign) return;  // counted by the guard
    if (seen == V::kTakeover || seen == V::kResync) {
      // The followed stream fell silent and a new one began (a restarted plant-sim or bridge),
      // or it went on elsewhere: the filter starts again.
      if (seen == V::kTakeover) ++stats_.stream_restarts;
      estimator_->restart();
      have_last_ = false;
      last_ = lucid::estimate_t{};
    }
    if (seen == V::kDuplicate) {
      if (have_last_ && last_.seq == s.seq) {
        if (s.sample_utime != last_.sample_utime) {
          ++stats_.refused;  // another sample under a seq already answered: not a retry
          return;
        }
        last_.utime = lucid::wall_utime();
        bus_.publish(channels_.estimate(), last_);
        ++stats_.duplicates_answered;
      }
      return;
    }
    if (seen == V::kOutOfOrder) return;  // counted by the tracker

    const int64_t elapsed = have_last_ ? s.seq - last_.seq : 1;
    const int64_t previous_sample_utime = last_.sample_utime;
    lucid::estimate_t& e = last_;
    estimator_->step(core_sample(s), elapsed, out_);
    fill_estimate(out_, e);
    if (have_last_ && s.sample_utime - previous_sample_utime > stale_after_us_) {
      e.status |= lucid::estimate_t::STATUS_STALE_INPUT;
    }
    e.sample_utime = s.sample_utime;
    e.seq = s.seq;
    e.stream_id = s.stream_id;
    e.source_id = source_id_;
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
  std::unique_ptr<AnyEstimator> estimator_;
  AnyOutput out_{};
  int64_t stale_after_us_;
  lucid::StreamGuard stream_;
  int64_t source_id_;
  int64_t silent_after_us_ = 100000;
  int64_t last_report_us_ = 0;
  int64_t reported_refused_ = 0;
  bool reported_silent_ = false;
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
    while (!lucid::stop_requested()) {
      bus.handle_for(100000);
      const int64_t now = lucid::monotonic_us();
      node.report(now);
      bus.report_errors(now);
    }

    const auto& t = node.tracker();
    const auto& st = node.stats();
    spdlog::info(
        "stopped: {} estimates, {} samples lost (seq gaps), {} duplicates answered, {} out of order, "
        "{} rejected, {} stale, {} filter resets, {} stream restarts (seq counts are since the last), "
        "{} handler errors, {} messages that did not decode, {} samples refused ({} of another stream, {} future "
        "seqs)",
        st.estimates, t.lost(), st.duplicates_answered, t.out_of_order(), st.rejected, st.stale, st.resets,
        st.stream_restarts, bus.handler_errors(), bus.decode_errors(),
        st.refused + node.stream().conflicts() + node.stream().future_seqs() + node.stream().invalid(),
        node.stream().conflicts(), node.stream().future_seqs());
    return 0;
  });
}
