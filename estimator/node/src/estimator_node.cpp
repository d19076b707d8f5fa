// SPDX-License-Identifier: MIT
#include "lucid/estimator/node/estimator_node.hpp"

#include <spdlog/spdlog.h>

#include "lucid/estimator/estimate_message.hpp"

namespace lucid::estimator {

static_assert(estimate_t::MODEL_BENCH_RANDOM_WALK == model_code::kBenchRandomWalk &&
                  estimate_t::MODEL_AGNOSTIC == model_code::kAgnostic && estimate_t::MODEL_EKF == model_code::kEkf &&
                  estimate_t::MODEL_ROBOT_FORCE == model_code::kRobotForce && kMaxStates == 12,
              "model codes or state size of the cores and of estimate_t differ");
static_assert(sensor_sample_t::X_R == static_cast<int32_t>(sensor_bit::kXr) &&
                  sensor_sample_t::XD_R == static_cast<int32_t>(sensor_bit::kXdR) &&
                  sensor_sample_t::XDD_R == static_cast<int32_t>(sensor_bit::kXddR) &&
                  sensor_sample_t::F_R == static_cast<int32_t>(sensor_bit::kFr) &&
                  sensor_sample_t::X_H == static_cast<int32_t>(sensor_bit::kXh) &&
                  sensor_sample_t::XD_H == static_cast<int32_t>(sensor_bit::kXdH) &&
                  sensor_sample_t::XDD_H == static_cast<int32_t>(sensor_bit::kXddH) &&
                  sensor_sample_t::F_I == static_cast<int32_t>(sensor_bit::kFi),
              "sensor bits of the core and of sensor_sample_t differ");
static_assert(estimate_t::STATUS_REJECTED_SAMPLE == static_cast<int32_t>(estimate_status::kRejectedSample) &&
                  estimate_t::STATUS_GATED_OUTLIER == static_cast<int32_t>(estimate_status::kGatedOutlier) &&
                  estimate_t::STATUS_DIVERGED == static_cast<int32_t>(estimate_status::kDiverged) &&
                  estimate_t::STATUS_STALE_INPUT == static_cast<int32_t>(estimate_status::kStaleInput) &&
                  estimate_t::STATUS_NOT_INITIALISED == static_cast<int32_t>(estimate_status::kNotInitialised),
              "status bits of the core and of estimate_t differ");

EstimatorNode::EstimatorNode(const SystemConfig& config, Bus& bus, const Channels& channels)
    : bus_(bus), channels_(channels), source_id_(new_random_id()), stream_(config, source_id_) {
  bus_.subscribe<sensor_sample_t>(channels_.sensor(), [this](const sensor_sample_t& s) { on_sample(s); });
}

void EstimatorNode::on_sample(const sensor_sample_t& s) {
  if (stream_.on_sample(s, bus_.now_us(), 0) != EstimateStream::Action::kNone) {
    stream_.stamp(bus_.wall_us());  // publication time: after the filter step
    bus_.publish(channels_.estimate(), stream_.estimate());
  }
}

void EstimatorNode::spin_once(int64_t timeout_us) {
  bus_.handle_for(timeout_us);
  const int64_t now = bus_.now_us();
  report(now);
  bus_.report_errors(now);
}

void EstimatorNode::run(const std::function<bool()>& stop) {
  while (!stop()) spin_once(100000);
}

void EstimatorNode::report(int64_t now_us) {
  const StreamGuard& g = stream_.stream();
  const bool silent = g.locked() && now_us - g.last_accept_us() > kSilentAfterUs;
  if (silent && !reported_silent_) {
    spdlog::warn("no sample of stream {} for {:.3f} s (last seq {}): the sample source is dead or stalled",
                 g.stream_id(), static_cast<double>(now_us - g.last_accept_us()) * 1e-6, g.tracker().last());
  }
  reported_silent_ = silent;
  if (now_us - last_report_us_ < 1000000) return;
  const int64_t refused = stream_.refused_total();
  if (refused != reported_refused_) {
    spdlog::warn("{} samples refused since the last report ({} from another stream, {} future seqs, {} in all)",
                 refused - reported_refused_, g.conflicts(), g.future_seqs(), refused);
    reported_refused_ = refused;
  }
  last_report_us_ = now_us;
}

std::string EstimatorNode::summary() const {
  const auto& t = stream_.stream().tracker();
  const auto& st = stream_.stats();
  return fmt::format(
      "{} estimates, {} samples lost (seq gaps), {} duplicates answered, {} out of order, {} rejected, {} stale, "
      "{} filter resets, {} stream restarts (seq counts are since the last), {} handler errors, {} messages that "
      "did not decode, {} samples refused ({} of another stream, {} future seqs)",
      st.estimates, t.lost(), st.duplicates_answered, t.out_of_order(), st.rejected, st.stale, stream_.filter_resets(),
      st.stream_restarts, bus_.handler_errors(), bus_.decode_errors(), stream_.refused_total(),
      stream_.stream().conflicts(), stream_.stream().future_seqs());
}

}  // namespace lucid::estimator
