// SPDX-License-Identifier: MIT
#include "lucid/estimator/node/estimator_node.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <lucid/actuator_cmd_t.hpp>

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

static_assert(estimator_status_t::TARE_UNSUPPORTED == static_cast<int8_t>(TareState::kUnsupported) &&
                  estimator_status_t::TARE_NONE == static_cast<int8_t>(TareState::kNone) &&
                  estimator_status_t::TARE_RUNNING == static_cast<int8_t>(TareState::kRunning) &&
                  estimator_status_t::TARE_DONE == static_cast<int8_t>(TareState::kDone) &&
                  estimator_status_t::TARE_MOVED == static_cast<int8_t>(TareState::kMoved) &&
                  estimator_status_t::TARE_NO_REFERENCE == static_cast<int8_t>(TareState::kNoReference) &&
                  estimator_status_t::TARE_IMPLAUSIBLE == static_cast<int8_t>(TareState::kImplausible),
              "tare states of the core and of estimator_status_t differ");

EstimatorNode::EstimatorNode(const SystemConfig& config, Bus& bus, const Channels& channels,
                             const std::optional<AuthKey>& key)
    : bus_(bus),
      channels_(channels),
      source_id_(new_random_id()),
      stream_(config, source_id_),
      loop_rate_hz_(config.loop.rate_hz),
      auth_(key, config.controller.require_auth, static_cast<int64_t>(config.controller.request_max_age_s * 1e6),
            bus.wall_us()) {
  bus_.subscribe<sensor_sample_t>(channels_.sensor(), [this](const sensor_sample_t& s) { on_sample(s); });
  bus_.subscribe<estimator_request_t>(channels_.estimator_request(),
                                      [this](const estimator_request_t& r) { on_request(r); });
  bus_.subscribe<controller_status_t>(channels_.controller_status(),
                                      [this](const controller_status_t& st) { on_controller_status(st); });
}

void EstimatorNode::on_sample(const sensor_sample_t& s) {
  const bool tare_running = stream_.tare().state == TareState::kRunning;
  if (stream_.on_sample(s, bus_.now_us(), 0) != EstimateStream::Action::kNone) {
    stream_.stamp(bus_.wall_us());  // publication time: after the filter step
    bus_.publish(channels_.estimate(), stream_.estimate());
  }
  if (tare_running && stream_.tare().state != TareState::kRunning) end_of_tare();
}

void EstimatorNode::end_of_tare() {
  const TareReport t = stream_.tare();
  switch (t.state) {
    case TareState::kDone:
      tare_reason_ = fmt::format("tare done: the correction becomes {:+.3f} N, faded in over estimator.tare_ramp_s",
                                 t.correction_n);
      break;
    case TareState::kMoved:
      tare_reason_ = "tare failed: the robot or human moved (estimator.tare_*_tolerance_*); the estimate is as before";
      break;
    case TareState::kImplausible:
      tare_reason_ = "tare refused: its correction exceeded estimator.tare_max_correction_n; the estimate is as before";
      break;
    default:
      tare_reason_ =
          "tare cancelled (the controller started, the filter restarted, or too few valid samples); the estimate is "
          "as before";
      break;
  }
  publish_status(tare_request_, true, tare_reason_);
  spdlog::info("{}", tare_reason_);
}

void EstimatorNode::on_controller_status(const controller_status_t& s) {
  const int64_t now = bus_.now_us();
  controller_heard_us_ = now;
  const bool exerts_force = s.mode != actuator_cmd_t::MODE_DISABLED && s.mode != actuator_cmd_t::MODE_ARMED &&
                            s.mode != actuator_cmd_t::MODE_FAULT;
  if (!exerts_force) return;
  controller_running_us_ = now;
  if (stream_.tare().state == TareState::kRunning) {
    stream_.cancel_tare();
    end_of_tare();
  }
}

void EstimatorNode::publish_status(const estimator_request_t& r, bool accepted, const std::string& reason) {
  const TareReport t = stream_.tare();
  status_.utime = bus_.wall_us();
  status_.source_id = source_id_;
  status_.session_id = r.session_id;
  status_.request_id = r.request_id;
  status_.accepted = accepted;
  status_.reason = reason;
  status_.tare = static_cast<int8_t>(t.state);
  status_.requests_unauthenticated = auth_.unauthenticated();
  status_.requests_replayed = auth_.replayed();
  status_.requests_stale = auth_.stale();
  status_.tare_correction_n = t.correction_n;
  status_.offset_std_n = t.offset_std_n;
  bus_.publish(channels_.estimator_status(), status_);
}

void EstimatorNode::on_request(const estimator_request_t& r) {
  // A cap before any work, the MAC included: a flood must not stall the sample path.
  const int64_t now_us = bus_.now_us();
  if (!request_cap_.allow(now_us)) return;
  const auto refuse = [&](const std::string& why) {
    spdlog::warn("request {} of session {} refused: {}", r.request_id, r.session_id, why);
    publish_status(r, false, why);
  };
  const int64_t wall = bus_.wall_us();
  if (const AuthVerdict v = auth_.check(channels_.estimator_request(), r, wall); v != AuthVerdict::kOk) {
    // Refusals have a budget of their own: a stranger's flood does not use up the operators'.
    if (!refusal_limit_.allow(now_us)) return;
    estimator_request_t unproven = r;
    if (is_unauthenticated(v)) unproven.session_id = 0;  // not the session it claims: no answer to it
    const std::string why = auth_.explain(v, r.session_id, r.utime, r.auth_counter, wall);
    spdlog::warn("request {} refused: {}", r.request_id, why);
    return publish_status(unproven, false, why);
  }
  if (!request_limit_.allow(now_us)) return;
  if (r.session_id == 0) return refuse("session_id 0 (allowed: a nonzero id)");
  if (r.session_id == tare_request_.session_id && r.request_id == tare_request_.request_id) {
    // A re-send of the tare's own request (clients repeat until answered): its state again.
    return publish_status(r, true, tare_reason_);
  }
  auto last = sessions_.find(r.session_id);
  if (last != sessions_.end() && r.request_id <= last->second.request_id) {
    return refuse(fmt::format("request_id {} is not above this session's last, {} (a replay?)", r.request_id,
                              last->second.request_id));
  }
  if (last == sessions_.end() && sessions_.size() >= kMaxSessions) {
    for (auto it = sessions_.begin(); it != sessions_.end();) {  // forget sessions past the clock tolerance
      it = it->second.utime < wall - auth_.max_age_us() ? sessions_.erase(it) : std::next(it);
    }
    if (sessions_.size() >= kMaxSessions) {
      return refuse(fmt::format("{} sessions asked within {:.1f} s (allowed: {})", sessions_.size(),
                                static_cast<double>(auth_.max_age_us()) * 1e-6, kMaxSessions));
    }
  }
  sessions_[r.session_id] = {r.request_id, r.utime};
  if (r.kind != estimator_request_t::KIND_TARE) {
    return refuse(fmt::format("kind {} (allowed: {} = tare)", static_cast<int>(r.kind),
                              static_cast<int>(estimator_request_t::KIND_TARE)));
  }
  if (!(r.tare_s >= kMinTareS && r.tare_s <= kMaxTareS)) {
    return refuse(fmt::format("tare_s = {} (allowed: {} to {} s)", r.tare_s, kMinTareS, kMaxTareS));
  }
  if (stream_.tare().state == TareState::kRunning) {
    return refuse(fmt::format("a tare is running (request {} of session {})", tare_request_.request_id,
                              tare_request_.session_id));
  }
  // A tare sets the estimate at rest to the calibration's rest force: with the controller
  // pushing, that would cancel a real force. Only while the controller is seen exerting none.
  if (controller_heard_us_ < 0 || now_us - controller_heard_us_ > kRequestClockToleranceUs) {
    return refuse("no CONTROLLER_STATUS in the last second: a tare needs the controller seen disarmed");
  }
  if (controller_running_us_ >= 0 && now_us - controller_running_us_ <= kRequestClockToleranceUs) {
    return refuse("the controller is running (a running mode in CONTROLLER_STATUS within 1 s): disarm it first");
  }
  const auto samples = static_cast<int64_t>(std::ceil(r.tare_s * loop_rate_hz_));
  switch (stream_.begin_tare(samples)) {
    case TareState::kRunning:
      tare_request_ = r;
      tare_reason_ = fmt::format("tare running over {} samples: keep robot and human at rest", samples);
      spdlog::info("tare over {} samples ({} s) for session {}", samples, r.tare_s, r.session_id);
      return publish_status(r, true, tare_reason_);
    case TareState::kNoReference:
      return refuse("the calibration has no rest period to tare against (calibration.rest_s = 0)");
    default:
      return refuse("estimator.model has no tare (only \"agnostic\" has)");
  }
}

void EstimatorNode::spin_once(int64_t timeout_us) {
  bus_.handle_for(timeout_us);
  report_now();
}

void EstimatorNode::report_now() {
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
  const int64_t requests_dropped = this->requests_dropped();
  if (requests_dropped != reported_dropped_) {
    spdlog::warn("{} requests dropped by the rate limit ({:.0f}/s) since the last report",
                 requests_dropped - reported_dropped_, kRequestRateHz);
    reported_dropped_ = requests_dropped;
  }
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
