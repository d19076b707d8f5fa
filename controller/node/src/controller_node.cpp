// SPDX-License-Identifier: MIT
#include "lucid/controller/node/controller_node.hpp"

#include <spdlog/spdlog.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>

#include "lucid/controller/setup.hpp"

namespace lucid::controller {

namespace {

using Cmd = actuator_cmd_t;
using Status = controller_status_t;
using Request = controller_request_t;

static_assert(Cmd::FLAG_SATURATED == static_cast<int32_t>(flag::kSaturated) &&
                  Cmd::FLAG_SLEW_LIMITED == static_cast<int32_t>(flag::kSlewLimited) &&
                  Cmd::FLAG_SAFE_STOP == static_cast<int32_t>(flag::kSafeStop) &&
                  Cmd::FLAG_DEGRADED == static_cast<int32_t>(flag::kDegraded) &&
                  Cmd::FLAG_RAMPING == static_cast<int32_t>(flag::kRamping),
              "command flags of the core and of actuator_cmd_t differ");
static_assert(Cmd::MODE_DISABLED == static_cast<int8_t>(Mode::kDisabled) &&
                  Cmd::MODE_ARMED == static_cast<int8_t>(Mode::kArmed) &&
                  Cmd::MODE_FF == static_cast<int8_t>(Mode::kFF) &&
                  Cmd::MODE_FF_ACC == static_cast<int8_t>(Mode::kFFAcc) &&
                  Cmd::MODE_FULL == static_cast<int8_t>(Mode::kFull) &&
                  Cmd::MODE_FAULT == static_cast<int8_t>(Mode::kFault),
              "modes of the core and of actuator_cmd_t differ");
static_assert(Status::FAULT_NAN_INPUT == static_cast<int32_t>(fault::kNanInput) &&
                  Status::FAULT_ESTIMATE == static_cast<int32_t>(fault::kEstimate) &&
                  Status::FAULT_SAMPLE_STALE == static_cast<int32_t>(fault::kSampleStale) &&
                  Status::FAULT_SEQ_GAP == static_cast<int32_t>(fault::kSeqGap) &&
                  Status::FAULT_SAMPLE_LOST == static_cast<int32_t>(fault::kSampleLost) &&
                  Status::FAULT_STREAM_CONFLICT == static_cast<int32_t>(fault::kStreamConflict) &&
                  Status::FAULT_HOST_LOST == static_cast<int32_t>(fault::kHostLost),
              "fault bits of the core and of controller_status_t differ");
static_assert(Status::REASON_ESTIMATE_DIVERGED == static_cast<int8_t>(Reason::kEstimateDiverged) &&
                  Status::REASON_SAMPLE_LOST == static_cast<int8_t>(Reason::kSampleLost) &&
                  Status::REASON_STREAM_CONFLICT == static_cast<int8_t>(Reason::kStreamConflict) &&
                  Status::REASON_ESTIMATE_IMPLAUSIBLE == static_cast<int8_t>(Reason::kEstimateImplausible) &&
                  Status::REASON_RECOVERED == static_cast<int8_t>(Reason::kRecovered) &&
                  Status::REASON_HOST_LOST == static_cast<int8_t>(Reason::kHostLost) &&
                  Status::REFUSAL_RUNNING == static_cast<int8_t>(Refusal::kRunning) &&
                  Status::REFUSAL_RATE_LIMITED == static_cast<int8_t>(Refusal::kRateLimited) &&
                  Status::REFUSAL_STREAM_CONFLICT == static_cast<int8_t>(Refusal::kStreamConflict) &&
                  Status::REFUSAL_UNAUTHENTICATED == static_cast<int8_t>(Refusal::kUnauthenticated) &&
                  Status::REFUSAL_REPLAYED == static_cast<int8_t>(Refusal::kReplayed) &&
                  Status::REFUSAL_STALE == static_cast<int8_t>(Refusal::kStale) &&
                  Request::KIND_SET_FORCE_TARGET == static_cast<int8_t>(RequestKind::kSetForceTarget),
              "reason, refusal or request codes of the core and of the messages differ");

}  // namespace

ControllerNode::ControllerNode(const SystemConfig& c, Bus& bus, const Channels& channels, RequestIntake& intake)
    : config_(c),
      bus_(bus),
      channels_(channels),
      intake_(intake),
      supervisor_config_(supervisor_config(c)),
      supervisor_(std::make_unique<Supervisor<double>>(supervisor_config_)),
      use_estimate_signals_(c.controller.signal_source == "estimate"),
      period_us_(static_cast<int64_t>(1e6 / c.loop.rate_hz)),
      stream_timeout_us_(seconds_to_us(c.loop.stream_timeout_s)),
      sample_timeout_us_(seconds_to_us(c.controller.sample_timeout_s)),
      status_period_us_(static_cast<int64_t>(1e6 / c.controller.status_rate_hz)),
      stream_(StreamGuardConfig{c.loop.rate_hz, kJumpMarginTicks, stream_timeout_us_}),
      timeline_offset_us_(bus.wall_us() - bus.now_us()),
      source_id_(new_random_id()),
      plausibility_(plausibility(c.controller)),
      pairing_(PairingConfig{seconds_to_us(c.controller.estimate_wait_s), sample_timeout_us_, kJumpMarginTicks,
                             plausibility_}) {
  bus_.subscribe<sensor_sample_t>(channels_.sensor(), [this](const sensor_sample_t& s) { on_sample(s); });
  bus_.subscribe<estimate_t>(channels_.estimate(), [this](const estimate_t& e) { on_estimate(e); });
  next_status_us_ = bus_.now_us();
}

void ControllerNode::run(const std::function<bool()>& stop) {
  while (!stop()) spin_once();
}

void ControllerNode::spin_once(int64_t max_wait_us) {
  poll();
  const int64_t now = bus_.now_us();
  // As before the node split: a mode change noted while the periodic status is due is
  // published once more on the next round.
  const auto take_due = [this] {
    const bool due = status_due_;
    status_due_ = false;
    return due;
  };
  if (now >= next_status_us_ || take_due()) {
    publish_status();
    next_status_us_ = now + status_period_us_;
    bus_.report_errors(now);
  }
  // Wake at least every 5 ms: checked requests and the sample timeout need the loop.
  const int64_t limit_us = std::clamp<int64_t>(max_wait_us, 0, kMaxWaitUs);
  bus_.handle_for(wait_budget_us(std::clamp<int64_t>(next_status_us_ - bus_.now_us(), 0, limit_us)));
}

int64_t ControllerNode::wait_budget_us(int64_t limit_us) const {
  if (!pairing_.waiting()) return limit_us;
  return std::clamp<int64_t>(pairing_.deadline_us() - bus_.now_us(), 0, limit_us);
}

void ControllerNode::poll() {
  const int64_t now = bus_.now_us();
  pairing_.poll(now);
  answer_due();
  // Silence counts from the last sample, or from this loop's own return after a stall of its
  // own (SIGSTOP, a VM pause): then the samples queued meanwhile get their chance first.
  if (last_poll_us_ != 0 && now - last_poll_us_ > sample_timeout_us_ / 2) awake_since_us_ = now;
  last_poll_us_ = now;
  // In lockstep the source waits for our answer: silence counts from the last one, and not
  // at all while a sample still waits for its estimate.
  const int64_t silent_from = std::max({stream_.last_accept_us(), awake_since_us_, last_answer_us_});
  if (stream_.locked() && !sample_lost_ && !pairing_.waiting() && now - silent_from > sample_timeout_us_) {
    sample_lost_ = true;
    const Mode before = supervisor_->mode();
    if (supervisor_->sample_lost() != Reason::kNone) {
      note_transition(before, supervisor_->mode(), false, Reason::kSampleLost);
      status_due_ = true;
    }
  }
  CheckedRequest r{};
  for (int i = 0; i < kRequestsPerPoll && intake_.pop(r); ++i) apply_request(r);
}

int64_t ControllerNode::conflicts() const { return stream_.conflicts() + pairing_.conflicts() + sample_conflicts_; }
int64_t ControllerNode::refused_samples() const {
  return rejected_samples_ + stream_.future_seqs() + stream_.invalid();
}

void ControllerNode::publish_status() {
  Status st{};
  st.utime = bus_.wall_us();
  st.mode = static_cast<int8_t>(supervisor_->mode());
  st.faults = static_cast<int32_t>(supervisor_->faults());
  const auto& g = supervisor_->gains();
  st.robot_mass_kg = g.robot_mass_kg;
  st.kp_acc_kg = g.kp_acc_kg;
  st.ki_acc_n_s_per_m = g.ki_acc_n_s_per_m;
  st.kp_force = g.kp_force;
  st.kd_force_s = g.kd_force_s;
  st.force_limit_n = supervisor_config_.limits.force_limit_n;
  st.samples = stream_.tracker().received();
  st.estimates = pairing_.estimates().received();
  st.commands = commands_;
  st.seq_gaps = stream_.tracker().lost();
  st.saturated = saturated_;
  st.last_seq = last_cmd_.seq;
  st.compute_us_p50 = compute_us_.quantile(0.5);
  st.compute_us_p99 = compute_us_.quantile(0.99);
  st.compute_us_max = static_cast<double>(compute_us_.max());
  st.latency_us_p50 = latency_us_.quantile(0.5);
  st.latency_us_p99 = latency_us_.quantile(0.99);
  st.latency_us_max = static_cast<double>(latency_us_.max());
  st.deadline_misses = latency_us_.count_above(period_us_);
  st.degraded = supervisor_->degraded();
  st.owner_session = supervisor_->owner_session();
  st.f_des_n = supervisor_->force_target_n();
  st.transition_reason = static_cast<int8_t>(last_reason_);
  st.transition_text = transition_text_;
  st.transitions = transitions_;
  st.estimate_stale = no_estimate_;
  st.degraded_ticks = degraded_ticks_;
  st.request_id = last_request_.request_id;
  st.request_session = last_request_.session_id;
  st.accepted = last_accepted_;
  st.refusal = static_cast<int8_t>(last_refusal_);
  st.refusal_text = last_request_.request_id != 0 ? last_refusal_text_ : "";
  st.stream_id = stream_.stream_id();
  st.source_id = source_id_;
  st.estimator_id = pairing_.estimator_id();
  st.stream_conflicts = conflicts();
  st.rejected_samples = refused_samples();
  st.rejected_estimates = rejected_estimates_;
  st.requests_received = intake_.received();
  st.requests_dropped = intake_.dropped();
  st.requests_unauthenticated = intake_.unauthenticated();
  st.requests_replayed = intake_.replayed();
  st.requests_stale = intake_.stale();
  st.drive_timeouts = drive_timeouts_;
  st.decode_errors = bus_.decode_errors() + intake_.decode_errors();
  st.sample_lost = sample_lost_;
  bus_.publish(channels_.controller_status(), st);
}

std::string ControllerNode::summary_json() const {
  const auto& est = pairing_.estimates();
  nlohmann::ordered_json j;
  j["mode"] = static_cast<int>(supervisor_->mode());
  j["faults"] = supervisor_->faults();
  j["degraded"] = supervisor_->degraded() ? 1 : 0;
  j["transitions"] = transitions_;
  j["commands"] = commands_;
  j["samples"] = stream_.tracker().received();
  j["samples_lost"] = stream_.tracker().lost();
  j["estimates"] = est.received();
  j["estimates_lost"] = est.lost();
  j["answered_without_estimate"] = no_estimate_;
  j["degraded_ticks"] = degraded_ticks_;
  j["fault_ticks"] = fault_ticks_;
  j["saturated"] = saturated_;
  j["safe_stops"] = safe_stops_;
  j["compute_us_p50"] = compute_us_.quantile(0.5);
  j["compute_us_p99"] = compute_us_.quantile(0.99);
  j["compute_us_max"] = compute_us_.max();
  j["latency_us_p50"] = latency_us_.quantile(0.5);
  j["latency_us_p99"] = latency_us_.quantile(0.99);
  j["latency_us_max"] = latency_us_.max();
  j["deadline_misses"] = latency_us_.count_above(period_us_);
  j["period_us"] = period_us_;
  j["stream_conflicts"] = conflicts();
  j["rejected_samples"] = refused_samples();
  j["rejected_estimates"] = rejected_estimates_;
  j["requests_received"] = intake_.received();
  j["requests_dropped"] = intake_.dropped();
  j["requests_unauthenticated"] = intake_.unauthenticated();
  j["requests_replayed"] = intake_.replayed();
  j["requests_stale"] = intake_.stale();
  j["drive_timeouts"] = drive_timeouts_;
  j["drive_restarts"] = supervisor_->drive_restarts();
  j["recoveries"] = supervisor_->recoveries();
  j["sample_lost"] = sample_lost_ ? 1 : 0;
  j["decode_errors"] = bus_.decode_errors() + intake_.decode_errors();
  return j.dump(2) + "\n";
}

void ControllerNode::log_summary() const {
  const auto& est = pairing_.estimates();
  spdlog::info(
      "stopped in {}: {} commands, {} samples ({} lost), {} estimates ({} lost), {} answered without an "
      "estimate, {} degraded, {} in fault, {} saturated, {} mode changes; latency p50 {} us p99 {} us max {} "
      "us, {} over one period; {} handler errors; {} stream conflicts, {} samples and {} estimates refused, "
      "{} drive timeouts, {} of {} requests dropped by the rate limit, {} refused as unauthenticated, {} as "
      "replayed, {} as stale, {} messages that did not decode",
      to_string(supervisor_->mode()), commands_, stream_.tracker().received(), stream_.tracker().lost(), est.received(),
      est.lost(), no_estimate_, degraded_ticks_, fault_ticks_, saturated_, transitions_, latency_us_.quantile(0.5),
      latency_us_.quantile(0.99), latency_us_.max(), latency_us_.count_above(period_us_), bus_.handler_errors(),
      conflicts(), refused_samples(), rejected_estimates_, drive_timeouts_, intake_.dropped(), intake_.received(),
      intake_.unauthenticated(), intake_.replayed(), intake_.stale(), bus_.decode_errors() + intake_.decode_errors());
}

void ControllerNode::restart_stream() {
  // The followed stream fell silent and another took over (a restarted plant or bridge):
  // a new experiment. Forget the old stream and start the supervisor afresh (DISABLED;
  // autostart again if configured).
  pairing_.restart();
  answered_ = false;
  sample_lost_ = false;
  in_safe_stop_ = false;
  last_sample_conflict_us_ = 0;
  last_cmd_ = Cmd{};
  supervisor_ = std::make_unique<Supervisor<double>>(supervisor_config_);
  spdlog::warn("sensor stream {} took over (the previous one was silent for {} s): supervisor reset to DISABLED",
               stream_.stream_id(), config_.loop.stream_timeout_s);
}

bool ControllerNode::conflict_recent(int64_t now_us) const {
  const int64_t last = std::max({last_sample_conflict_us_, pairing_.last_conflict_us(), stream_.last_conflict_us()});
  return last != 0 && now_us - last < stream_timeout_us_;
}

void ControllerNode::on_sample(const sensor_sample_t& s) {
  const int64_t arrival_us = bus_.now_us();
  const int64_t lost_before = stream_.tracker().lost();
  const auto v = stream_.observe(s.stream_id, s.seq, arrival_us);
  using V = StreamGuard::Verdict;
  switch (v) {
    case V::kInvalid:
    case V::kFutureSeq:
    case V::kForeign:  // counted by the guard
      return;
    case V::kOutOfOrder:
      ++rejected_samples_;
      return;
    case V::kDuplicate:
      if (pairing_.on_repeated_sample(s) == EstimatePairing::Repeat::kConflict) {
        ++sample_conflicts_;  // two different samples for one seq: a forger or a second producer
        last_sample_conflict_us_ = arrival_us;
      } else if (answered_ && last_cmd_.seq == s.seq) {
        republish();  // a lockstep retry: the same answer again
      }
      return;
    case V::kTakeover:
      restart_stream();
      break;
    default:
      break;
  }
  sample_lost_ = false;
  // A resynchronised stream (silent, then elsewhere) counts as a gap beyond any limit: engaged,
  // it faults and stays latched; nothing restarts.
  const int64_t seq_gap = seq_gap_for(v, stream_.tracker().lost() - lost_before, config_.controller.max_seq_gap);
  // Lateness on this host's monotonic clock against the stream's own timeline: no wall clock,
  // so neither another host's clock nor a step of either moves it (docs/SAFETY.md).
  if (v == V::kFirst || v == V::kTakeover || v == V::kResync) lateness_.restart();
  pairing_.on_new_sample(s, arrival_us, lateness_.on_sample(s.sample_utime, arrival_us), seq_gap);
  answer_due();
}

void ControllerNode::on_estimate(const estimate_t& e) {
  using EV = EstimatePairing::EstimateVerdict;
  const int64_t stream = stream_.locked() ? stream_.stream_id() : 0;
  switch (pairing_.on_estimate(e, stream, stream_.tracker().last(), bus_.now_us())) {
    case EV::kRejected:
    case EV::kImplausible:
      ++rejected_estimates_;
      return;
    case EV::kNewestAgain:
      if (answered_ && last_cmd_.seq == e.seq) republish();
      return;
    case EV::kStored:
      answer_due();
      return;
    case EV::kOld:
    case EV::kConflict:  // counted by the pairing
      return;
  }
}

void ControllerNode::answer_due() {
  EstimatePairing::Due d{};
  while (pairing_.pop_due(d)) answer(d.stored, d.arrival_us);
}

void ControllerNode::apply_request(const CheckedRequest& c) {
  const Request& r = c.msg;
  RequestOut out{false, c.refusal};
  std::string text = c.text;
  const Mode before = supervisor_->mode();
  if (c.refusal == Refusal::kNone) {
    RequestIn<double> in{};
    in.kind = static_cast<RequestKind>(r.kind);
    in.session = r.session_id;
    in.mode = static_cast<Mode>(r.mode);
    in.gains = {r.robot_mass_kg, r.kp_acc_kg, r.ki_acc_n_s_per_m, r.kp_force, r.kd_force_s};
    in.stable_modes = c.stable_modes;
    in.f_des_n = r.f_des_n;
    out = supervisor_->request(in);
    if (out.accepted && supervisor_->mode() != before) {
      note_transition(before, supervisor_->mode(), supervisor_->degraded(), Reason::kRequest);
    }
  }
  if (text.empty() && !out.accepted) text = to_string(out.refusal);
  intake_.set_running(running());
  intake_.set_owner(supervisor_->owner_session());
  last_request_ = r;
  last_accepted_ = out.accepted;
  last_refusal_ = out.refusal;
  last_refusal_text_ = out.accepted ? "" : text;
  RequestOutcome o{};
  o.request_id = r.request_id;
  o.session_id = r.session_id;
  o.kind = r.kind;
  o.accepted = out.accepted;
  o.refusal = out.refusal;
  o.mode_after = supervisor_->mode();
  std::snprintf(o.text, sizeof o.text, "%s", text.c_str());
  intake_.done(o);
  publish_status();
}

void ControllerNode::note_transition(Mode from, Mode to, bool degraded, Reason why) {
  ++transitions_;
  last_reason_ = why;
  transition_text_ = to_string(why);
  const bool bad = to == Mode::kFault || degraded;
  spdlog::log(bad ? spdlog::level::warn : spdlog::level::info, "mode {} -> {}{}: {}", to_string(from), to_string(to),
              degraded ? " (degraded)" : "", transition_text_);
}

void ControllerNode::republish() {
  last_cmd_.utime = bus_.wall_us();
  bus_.publish(channels_.command(), last_cmd_);
}

void ControllerNode::answer(const EstimatePairing::StoredSample& stored, int64_t arrival_us) {
  const sensor_sample_t& s = stored.sample;
  bool mismatch = false;
  const estimate_t* e = pairing_.estimate_for(s, mismatch);
  if (mismatch) ++rejected_estimates_;  // not the estimate of this sample
  const int64_t age_ticks = e != nullptr ? s.seq - e->seq : -1;
  TickInput<double> in = tick_input(s, e, age_ticks, config_.controller.max_estimate_age_ticks, use_estimate_signals_,
                                    static_cast<double>(stored.lateness_us) * 1e-6, stored.seq_gap);
  if (in.estimate == EstimateHealth::kStale && pairing_.implausible_seq() == s.seq) {
    in.estimate = EstimateHealth::kImplausible;
  }
  add_sample_checks(s, plausibility_, in);
  in.stream_conflict = in.stream_conflict || conflict_recent(arrival_us);  // the drive's DRIVE_CONFLICT, or ours
  if (in.drive_timeout) ++drive_timeouts_;
  if (!in.sample_plausible) ++rejected_samples_;
  if (in.estimate != EstimateHealth::kOk) ++no_estimate_;
  const TickOutput<double> out = supervisor_->step(in);
  if (out.transition != Reason::kNone) {
    note_transition(out.previous_mode, out.mode, out.degraded, out.transition);
    status_due_ = true;
  }
  const Command<double>& c = out.command;
  Cmd& cmd = last_cmd_;
  fill_command(out, s, in.estimate != EstimateHealth::kOk, cmd);
  cmd.stream_id = s.stream_id;
  cmd.source_id = source_id_;
  cmd.utime = bus_.wall_us();
  bus_.publish(channels_.command(), cmd);
  answered_ = true;
  ++commands_;
  if (c.flags & flag::kSaturated) ++saturated_;
  const bool safe_stop = (c.flags & flag::kSafeStop) != 0U;
  if (safe_stop && !in_safe_stop_) ++safe_stops_;
  in_safe_stop_ = safe_stop;
  if (out.mode == Mode::kFault) ++fault_ticks_;
  if (out.degraded) ++degraded_ticks_;
  intake_.set_running(is_running(out.mode));
  last_answer_us_ = bus_.now_us();
  compute_us_.record(last_answer_us_ - arrival_us);
  latency_us_.record(last_answer_us_ + timeline_offset_us_ - s.sample_utime);
}

}  // namespace lucid::controller
