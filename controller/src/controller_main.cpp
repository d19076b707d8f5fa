// SPDX-License-Identifier: MIT
// lucid-controller: the supervisor around the transparency law. Answers every sensor sample
// with one actuator_cmd_t on COMMAND: with its estimate when that arrives within
// controller.estimate_wait_s, otherwise without it (the supervisor then degrades or stops).
// Takes controller_request_t on CONTROLLER_REQUEST (read and checked on a thread of its own,
// rate-limited: request_intake.hpp) and publishes controller_status_t on CONTROLLER_STATUS at
// status_rate_hz, on every mode change and after every request. Every input is checked as
// docs/SAFETY.md says: one sample stream and one estimator followed (a second publisher is a
// conflict), no future seq, plausible values, a sample timeout.

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <iterator>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/controller_request_t.hpp>
#include <lucid/controller_status_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <memory>
#include <optional>
#include <vector>

#include "lucid/common/bus.hpp"
#include "lucid/common/config.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/common/histogram.hpp"
#include "lucid/common/process.hpp"
#include "lucid/common/same_bits.hpp"
#include "lucid/common/seq_tracker.hpp"
#include "lucid/common/stream_guard.hpp"
#include "lucid/controller/command_message.hpp"
#include "lucid/controller/setup.hpp"
#include "lucid/controller/supervisor.hpp"
#include "request_intake.hpp"

namespace {

namespace ctl = lucid::controller;
using Cmd = lucid::actuator_cmd_t;
using Status = lucid::controller_status_t;
using Request = lucid::controller_request_t;

static_assert(Cmd::FLAG_SATURATED == static_cast<int32_t>(ctl::flag::kSaturated) &&
                  Cmd::FLAG_SLEW_LIMITED == static_cast<int32_t>(ctl::flag::kSlewLimited) &&
                  Cmd::FLAG_SAFE_STOP == static_cast<int32_t>(ctl::flag::kSafeStop) &&
                  Cmd::FLAG_DEGRADED == static_cast<int32_t>(ctl::flag::kDegraded) &&
                  Cmd::FLAG_RAMPING == static_cast<int32_t>(ctl::flag::kRamping),
              "command flags of the core and of actuator_cmd_t differ");
static_assert(Cmd::MODE_DISABLED == static_cast<int8_t>(ctl::Mode::kDisabled) &&
                  Cmd::MODE_ARMED == static_cast<int8_t>(ctl::Mode::kArmed) &&
                  Cmd::MODE_FF == static_cast<int8_t>(ctl::Mode::kFF) &&
                  Cmd::MODE_FF_ACC == static_cast<int8_t>(ctl::Mode::kFFAcc) &&
                  Cmd::MODE_FULL == static_cast<int8_t>(ctl::Mode::kFull) &&
                  Cmd::MODE_FAULT == static_cast<int8_t>(ctl::Mode::kFault),
              "modes of the core and of actuator_cmd_t differ");
static_assert(Status::FAULT_NAN_INPUT == static_cast<int32_t>(ctl::fault::kNanInput) &&
                  Status::FAULT_ESTIMATE == static_cast<int32_t>(ctl::fault::kEstimate) &&
                  Status::FAULT_SAMPLE_STALE == static_cast<int32_t>(ctl::fault::kSampleStale) &&
                  Status::FAULT_SEQ_GAP == static_cast<int32_t>(ctl::fault::kSeqGap) &&
                  Status::FAULT_SAMPLE_LOST == static_cast<int32_t>(ctl::fault::kSampleLost) &&
                  Status::FAULT_STREAM_CONFLICT == static_cast<int32_t>(ctl::fault::kStreamConflict),
              "fault bits of the core and of controller_status_t differ");
static_assert(Status::REASON_ESTIMATE_DIVERGED == static_cast<int8_t>(ctl::Reason::kEstimateDiverged) &&
                  Status::REASON_SAMPLE_LOST == static_cast<int8_t>(ctl::Reason::kSampleLost) &&
                  Status::REASON_STREAM_CONFLICT == static_cast<int8_t>(ctl::Reason::kStreamConflict) &&
                  Status::REASON_ESTIMATE_IMPLAUSIBLE == static_cast<int8_t>(ctl::Reason::kEstimateImplausible) &&
                  Status::REASON_RECOVERED == static_cast<int8_t>(ctl::Reason::kRecovered) &&
                  Status::REFUSAL_RUNNING == static_cast<int8_t>(ctl::Refusal::kRunning) &&
                  Status::REFUSAL_RATE_LIMITED == static_cast<int8_t>(ctl::Refusal::kRateLimited) &&
                  Status::REFUSAL_STREAM_CONFLICT == static_cast<int8_t>(ctl::Refusal::kStreamConflict) &&
                  Request::KIND_SET_FORCE_TARGET == static_cast<int8_t>(ctl::RequestKind::kSetForceTarget),
              "reason, refusal or request codes of the core and of the messages differ");

class ControllerNode {
 public:
  ControllerNode(const lucid::SystemConfig& c, lucid::Bus& bus, const lucid::Channels& channels,
                 ctl::RequestIntake& intake)
      : config_(c),
        bus_(bus),
        channels_(channels),
        intake_(intake),
        supervisor_config_(ctl::supervisor_config(c)),
        supervisor_(std::make_unique<ctl::Supervisor<double>>(supervisor_config_)),
        use_estimate_signals_(c.controller.signal_source == "estimate"),
        wait_us_(static_cast<int64_t>(c.controller.estimate_wait_s * 1e6)),
        period_us_(static_cast<int64_t>(1e6 / c.loop.rate_hz)),
        stream_timeout_us_(static_cast<int64_t>(c.loop.stream_timeout_s * 1e6)),
        sample_timeout_us_(static_cast<int64_t>(c.controller.sample_timeout_s * 1e6)),
        stream_(lucid::StreamGuardConfig{c.loop.rate_hz, kJumpMarginTicks, stream_timeout_us_}),
        source_id_(lucid::new_random_id()),
        plausibility_(ctl::plausibility(c.controller)) {
    bus_.subscribe<lucid::sensor_sample_t>(channels_.sensor(),
                                           [this](const lucid::sensor_sample_t& s) { on_sample(s); });
    bus_.subscribe<lucid::estimate_t>(channels_.estimate(), [this](const lucid::estimate_t& e) { on_estimate(e); });
  }

  [[nodiscard]] uint32_t stable_modes() const { return supervisor_config_.stable_modes; }
  [[nodiscard]] int64_t source_id() const { return source_id_; }

  /// Answers a sample whose estimate did not come in time, applies checked requests and
  /// watches the sample stream for silence. Call from the loop.
  void poll() {
    const int64_t now = lucid::monotonic_us();
    if (pending_ && now >= pending_deadline_us_) {
      pending_ = false;
      estimate_lost_ = true;  // until one catches up, do not wait again
      answer(ring_[slot(pending_seq_)], pending_arrival_us_);
    }
    // Silence counts from the last sample, or from this loop's own return after a stall of its
    // own (SIGSTOP, a VM pause): then the samples queued meanwhile get their chance first.
    if (last_poll_us_ != 0 && now - last_poll_us_ > sample_timeout_us_ / 2) awake_since_us_ = now;
    last_poll_us_ = now;
    // In lockstep the source waits for our answer: silence counts from the last one, and not
    // at all while a sample still waits for its estimate.
    const int64_t silent_from = std::max({stream_.last_accept_us(), awake_since_us_, last_answer_us_});
    if (stream_.locked() && !sample_lost_ && !pending_ && now - silent_from > sample_timeout_us_) {
      sample_lost_ = true;
      const ctl::Mode before = supervisor_->mode();
      if (supervisor_->sample_lost() != ctl::Reason::kNone) {
        note_transition(before, supervisor_->mode(), false, ctl::Reason::kSampleLost);
        status_due_ = true;
      }
    }
    ctl::CheckedRequest r{};
    for (int i = 0; i < kRequestsPerPoll && intake_.pop(r); ++i) apply_request(r);
  }

  /// Microseconds until poll() has work (or `limit_us`).
  [[nodiscard]] int64_t wait_budget_us(int64_t limit_us) const {
    if (!pending_) return limit_us;
    return std::clamp<int64_t>(pending_deadline_us_ - lucid::monotonic_us(), 0, limit_us);
  }

  void publish_status() {
    Status st{};
    st.utime = lucid::wall_utime();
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
    st.estimates = estimates_.received();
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
    st.estimator_id = estimator_id_;
    st.stream_conflicts = stream_.conflicts() + estimate_conflicts_ + sample_conflicts_;
    st.rejected_samples = rejected_samples_ + stream_.future_seqs() + stream_.invalid();
    st.rejected_estimates = rejected_estimates_;
    st.requests_received = intake_.received();
    st.requests_dropped = intake_.dropped();
    st.drive_timeouts = drive_timeouts_;
    st.decode_errors = bus_.decode_errors() + intake_.decode_errors();
    st.sample_lost = sample_lost_;
    bus_.publish(channels_.controller_status(), st);
  }

  [[nodiscard]] bool running() const { return ctl::is_running(supervisor_->mode()); }

  [[nodiscard]] std::string summary_json() const {
    return fmt::format(
        "{{\n  \"mode\": {},\n  \"faults\": {},\n  \"degraded\": {},\n  \"transitions\": {},\n"
        "  \"commands\": {},\n  \"samples\": {},\n  \"samples_lost\": {},\n"
        "  \"estimates\": {},\n  \"estimates_lost\": {},\n  \"answered_without_estimate\": {},\n"
        "  \"degraded_ticks\": {},\n  \"fault_ticks\": {},\n"
        "  \"saturated\": {},\n  \"safe_stops\": {},\n  \"compute_us_p50\": {},\n  \"compute_us_p99\": {},\n"
        "  \"compute_us_max\": {},\n  \"latency_us_p50\": {},\n  \"latency_us_p99\": {},\n  \"latency_us_max\": {},\n"
        "  \"deadline_misses\": {},\n  \"period_us\": {},\n  \"stream_conflicts\": {},\n  \"rejected_samples\": {},\n"
        "  \"rejected_estimates\": {},\n  \"requests_received\": {},\n  \"requests_dropped\": {},\n"
        "  \"drive_timeouts\": {},\n  \"drive_restarts\": {},\n  \"recoveries\": {},\n  \"sample_lost\": {},\n"
        "  \"decode_errors\": {}\n}}\n",
        static_cast<int>(supervisor_->mode()), supervisor_->faults(), supervisor_->degraded() ? 1 : 0, transitions_,
        commands_, stream_.tracker().received(), stream_.tracker().lost(), estimates_.received(), estimates_.lost(),
        no_estimate_, degraded_ticks_, fault_ticks_, saturated_, safe_stop_ticks_, compute_us_.quantile(0.5),
        compute_us_.quantile(0.99), compute_us_.max(), latency_us_.quantile(0.5), latency_us_.quantile(0.99),
        latency_us_.max(), latency_us_.count_above(period_us_), period_us_,
        stream_.conflicts() + estimate_conflicts_ + sample_conflicts_,
        rejected_samples_ + stream_.future_seqs() + stream_.invalid(), rejected_estimates_, intake_.received(),
        intake_.dropped(), drive_timeouts_, supervisor_->drive_restarts(), supervisor_->recoveries(),
        sample_lost_ ? 1 : 0, bus_.decode_errors() + intake_.decode_errors());
  }

  void log_summary() const {
    spdlog::info(
        "stopped in {}: {} commands, {} samples ({} lost), {} estimates ({} lost), {} answered without an "
        "estimate, {} degraded, {} in fault, {} saturated, {} mode changes; latency p50 {} us p99 {} us max {} "
        "us, {} over one period; {} handler errors; {} stream conflicts, {} samples and {} estimates refused, "
        "{} drive timeouts, {} of {} requests dropped by the rate limit, {} messages that did not decode",
        ctl::to_string(supervisor_->mode()), commands_, stream_.tracker().received(), stream_.tracker().lost(),
        estimates_.received(), estimates_.lost(), no_estimate_, degraded_ticks_, fault_ticks_, saturated_, transitions_,
        latency_us_.quantile(0.5), latency_us_.quantile(0.99), latency_us_.max(), latency_us_.count_above(period_us_),
        bus_.handler_errors(), stream_.conflicts() + estimate_conflicts_ + sample_conflicts_,
        rejected_samples_ + stream_.future_seqs() + stream_.invalid(), rejected_estimates_, drive_timeouts_,
        intake_.dropped(), intake_.received(), bus_.decode_errors() + intake_.decode_errors());
  }

 private:
  static constexpr std::size_t kRing = 8192;  // 1.6 s of samples/estimates: a backlog still matches
  static constexpr int64_t kJumpMarginTicks = 50;
  static constexpr int kRequestsPerPoll = 2;
  static std::size_t slot(int64_t seq) { return static_cast<std::size_t>(seq) % kRing; }

  struct StoredSample {
    lucid::sensor_sample_t sample{};
    int64_t arrival_wall_us = 0;
    int64_t seq_gap = 0;
  };

  void restart_stream() {
    // The followed stream fell silent and another took over (a restarted plant or bridge):
    // a new experiment. Forget the old stream and start the supervisor afresh (DISABLED;
    // autostart again if configured).
    estimates_ = lucid::SeqTracker{};
    pending_ = false;
    estimate_lost_ = false;
    have_estimate_ = false;
    answered_ = false;
    sample_lost_ = false;
    last_conflict_us_ = 0;
    last_cmd_ = Cmd{};
    supervisor_ = std::make_unique<ctl::Supervisor<double>>(supervisor_config_);
    spdlog::warn("sensor stream {} took over (the previous one was silent for {} s): supervisor reset to DISABLED",
                 stream_.stream_id(), config_.loop.stream_timeout_s);
  }

  /// The measured values of two samples of one seq are the same (a retry, not a forgery).
  static bool same_sample(const lucid::sensor_sample_t& a, const lucid::sensor_sample_t& b) {
    const double va[] = {a.x_r, a.xd_r, a.xdd_r, a.f_r, a.x_h, a.xd_h, a.xdd_h, a.f_i};
    const double vb[] = {b.x_r, b.xd_r, b.xdd_r, b.f_r, b.x_h, b.xd_h, b.xdd_h, b.f_i};
    for (std::size_t i = 0; i < std::size(va); ++i) {
      if (!lucid::same_bits(va[i], vb[i])) return false;
    }
    return a.sample_utime == b.sample_utime && a.valid == b.valid;
  }

  /// The estimate's values are possible, and its f_i moved no faster than a strap can.
  [[nodiscard]] bool plausible_estimate(const lucid::estimate_t& e) const {
    if (!ctl::plausible_estimate(e, plausibility_)) return false;
    const bool healthy = (static_cast<uint32_t>(e.status) &
                          (lucid::estimate_status::kDiverged | lucid::estimate_status::kNotInitialised)) == 0U;
    if (healthy && have_estimate_) {
      const int64_t ticks = e.seq - estimates_.last();
      if (ticks > 0 && ticks <= kJumpMarginTicks) {
        const lucid::estimate_t& prev = est_ring_[slot(estimates_.last())];
        if (prev.seq == estimates_.last() &&
            std::fabs(e.f_i - prev.f_i) > plausibility_.max_estimate_step_n * static_cast<double>(ticks)) {
          return false;
        }
      }
    }
    return true;
  }

  void note_conflict(int64_t now_us) { last_conflict_us_ = now_us; }
  [[nodiscard]] bool conflict_recent(int64_t now_us) const {
    const int64_t last = std::max(last_conflict_us_, stream_.last_conflict_us());
    return last != 0 && now_us - last < stream_timeout_us_;
  }

  void on_sample(const lucid::sensor_sample_t& s) {
    const int64_t arrival_us = lucid::monotonic_us();
    const int64_t lost_before = stream_.tracker().lost();
    const auto v = stream_.observe(s.stream_id, s.seq, arrival_us);
    using V = lucid::StreamGuard::Verdict;
    switch (v) {
      case V::kInvalid:
      case V::kFutureSeq:
      case V::kForeign:  // counted by the guard
        return;
      case V::kOutOfOrder:
        ++rejected_samples_;
        return;
      case V::kDuplicate: {
        const StoredSample& stored = ring_[slot(s.seq)];
        if (stored.sample.seq == s.seq && !same_sample(stored.sample, s)) {
          ++sample_conflicts_;  // two different samples for one seq: a forger or a second producer
          note_conflict(arrival_us);
          return;
        }
        if (answered_ && last_cmd_.seq == s.seq) republish();  // a lockstep retry: same answer again
        return;
      }
      case V::kTakeover:
        restart_stream();
        break;
      default:
        break;
    }
    sample_lost_ = false;
    if (pending_) {  // the previous sample is still waiting: answer it now, its estimate is late
      pending_ = false;
      estimate_lost_ = true;
      answer(ring_[slot(pending_seq_)], pending_arrival_us_);
    }
    StoredSample& stored = ring_[slot(s.seq)];
    stored.sample = s;
    stored.arrival_wall_us = lucid::wall_utime();
    // A resynchronised stream (silent, then elsewhere) counts as a gap beyond any limit: engaged,
    // it faults and stays latched; nothing restarts.
    stored.seq_gap = v == V::kGap      ? stream_.tracker().lost() - lost_before
                     : v == V::kResync ? config_.controller.max_seq_gap + 1
                                       : 0;
    const bool estimate_came_first =
        have_estimate_ && est_ring_[slot(s.seq)].seq == s.seq && estimates_.last() >= s.seq;
    // Answer now if its estimate came first, or if the estimator is not answering (do not wait).
    if (estimate_came_first || estimate_lost_ || wait_us_ == 0) {
      answer(stored, arrival_us);
    } else {
      pending_ = true;
      pending_seq_ = s.seq;
      pending_arrival_us_ = arrival_us;
      pending_deadline_us_ = arrival_us + wait_us_;
    }
  }

  void on_estimate(const lucid::estimate_t& e) {
    const int64_t arrival_us = lucid::monotonic_us();
    if (e.source_id == 0 || e.stream_id == 0 || e.seq < 0 || !stream_.locked() || e.stream_id != stream_.stream_id()) {
      ++rejected_estimates_;  // not an estimate of the stream this controller follows
      return;
    }
    if (e.seq - stream_.tracker().last() > kJumpMarginTicks) {  // both >= 0: no overflow
      ++rejected_estimates_;                                    // answers a sample far in the future: forged or corrupt
      return;
    }
    if (estimator_id_ != e.source_id) {
      // A restarted estimator (a new id) is accepted once the old one was silent for the sample
      // timeout; a second one while it lives is a conflict.
      const bool followed_alive = estimator_id_ != 0 && arrival_us - last_estimate_us_ < sample_timeout_us_;
      if (followed_alive) {
        ++estimate_conflicts_;  // a second estimator on this stream: never merged
        note_conflict(arrival_us);
        return;
      }
      estimator_id_ = e.source_id;
      estimates_ = lucid::SeqTracker{};
      have_estimate_ = false;
    }
    if (have_estimate_ && e.seq <= estimates_.last()) {
      const lucid::estimate_t& stored = est_ring_[slot(e.seq)];
      if (stored.seq == e.seq && stored.stream_id == e.stream_id && !lucid::same_bits(stored.f_i, e.f_i)) {
        ++estimate_conflicts_;  // two different estimates for one sample: a forger raced the estimator
        note_conflict(arrival_us);
        return;
      }
      if (e.seq == estimates_.last() && answered_ && last_cmd_.seq == e.seq) republish();
      return;  // a duplicate (lockstep retry) or an old one
    }
    if (!plausible_estimate(e)) {
      ++rejected_estimates_;
      implausible_seq_ = e.seq;
      return;
    }
    static_cast<void>(estimates_.observe(e.seq));
    last_estimate_us_ = arrival_us;
    est_ring_[slot(e.seq)] = e;
    have_estimate_ = true;
    if (e.seq >= stream_.tracker().last()) estimate_lost_ = false;  // caught up
    if (pending_ && pending_seq_ == e.seq) {
      pending_ = false;
      answer(ring_[slot(e.seq)], arrival_us);
    }
  }

  void apply_request(const ctl::CheckedRequest& c) {
    const Request& r = c.msg;
    ctl::RequestOut out{false, c.refusal};
    std::string text = c.text;
    const ctl::Mode before = supervisor_->mode();
    if (c.refusal == ctl::Refusal::kNone) {
      ctl::RequestIn<double> in{};
      in.kind = static_cast<ctl::RequestKind>(r.kind);
      in.session = r.session_id;
      in.mode = static_cast<ctl::Mode>(r.mode);
      in.gains = {r.robot_mass_kg, r.kp_acc_kg, r.ki_acc_n_s_per_m, r.kp_force, r.kd_force_s};
      in.stable_modes = c.stable_modes;
      in.f_des_n = r.f_des_n;
      out = supervisor_->request(in);
      if (out.accepted && supervisor_->mode() != before) {
        note_transition(before, supervisor_->mode(), supervisor_->degraded(), ctl::Reason::kRequest);
      }
    }
    if (text.empty() && !out.accepted) text = ctl::to_string(out.refusal);
    intake_.set_running(running());
    intake_.set_owner(supervisor_->owner_session());
    last_request_ = r;
    last_accepted_ = out.accepted;
    last_refusal_ = out.refusal;
    last_refusal_text_ = out.accepted ? "" : text;
    ctl::RequestOutcome o{};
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

  void note_transition(ctl::Mode from, ctl::Mode to, bool degraded, ctl::Reason why) {
    ++transitions_;
    last_reason_ = why;
    transition_text_ = ctl::to_string(why);
    const bool bad = to == ctl::Mode::kFault || degraded;
    spdlog::log(bad ? spdlog::level::warn : spdlog::level::info, "mode {} -> {}{}: {}", ctl::to_string(from),
                ctl::to_string(to), degraded ? " (degraded)" : "", transition_text_);
  }

  void republish() {
    last_cmd_.utime = lucid::wall_utime();
    bus_.publish(channels_.command(), last_cmd_);
  }

  void answer(const StoredSample& stored, int64_t arrival_us) {
    const lucid::sensor_sample_t& s = stored.sample;
    // The freshest estimate at or before this sample, of this very sample stream.
    const lucid::estimate_t* e = nullptr;
    if (have_estimate_) {
      const lucid::estimate_t& same = est_ring_[slot(s.seq)];
      if (same.seq == s.seq) {
        e = &same;
      } else if (estimates_.last() <= s.seq) {
        e = &est_ring_[slot(estimates_.last())];
      }
      if (e != nullptr && (e->stream_id != s.stream_id || (e->seq == s.seq && e->sample_utime != s.sample_utime))) {
        ++rejected_estimates_;  // not the estimate of this sample
        e = nullptr;
      }
    }
    const int64_t age_ticks = e != nullptr ? s.seq - e->seq : -1;
    ctl::TickInput<double> in =
        ctl::tick_input(s, e, age_ticks, config_.controller.max_estimate_age_ticks, use_estimate_signals_,
                        static_cast<double>(stored.arrival_wall_us - s.sample_utime) * 1e-6, stored.seq_gap);
    if (in.estimate == ctl::EstimateHealth::kStale && implausible_seq_ == s.seq) {
      in.estimate = ctl::EstimateHealth::kImplausible;
    }
    ctl::add_sample_checks(s, plausibility_, in);
    in.stream_conflict = in.stream_conflict || conflict_recent(arrival_us);  // the drive's DRIVE_CONFLICT, or ours
    if (in.drive_timeout) ++drive_timeouts_;
    if (!in.sample_plausible) ++rejected_samples_;
    if (in.estimate != ctl::EstimateHealth::kOk) ++no_estimate_;
    const ctl::TickOutput<double> out = supervisor_->step(in);
    if (out.transition != ctl::Reason::kNone) {
      note_transition(out.previous_mode, out.mode, out.degraded, out.transition);
      status_due_ = true;
    }
    const ctl::Command<double>& c = out.command;
    Cmd& cmd = last_cmd_;
    ctl::fill_command(out, s, in.estimate != ctl::EstimateHealth::kOk, cmd);
    cmd.stream_id = s.stream_id;
    cmd.source_id = source_id_;
    cmd.utime = lucid::wall_utime();
    bus_.publish(channels_.command(), cmd);
    answered_ = true;
    ++commands_;
    if (c.flags & ctl::flag::kSaturated) ++saturated_;
    if (c.flags & ctl::flag::kSafeStop) ++safe_stop_ticks_;
    if (out.mode == ctl::Mode::kFault) ++fault_ticks_;
    if (out.degraded) ++degraded_ticks_;
    intake_.set_running(ctl::is_running(out.mode));
    last_answer_us_ = lucid::monotonic_us();
    compute_us_.record(last_answer_us_ - arrival_us);
    latency_us_.record(cmd.utime - s.sample_utime);
  }

 public:
  /// A mode change happened since the last call (the loop publishes the status at once).
  bool take_status_due() {
    const bool due = status_due_;
    status_due_ = false;
    return due;
  }

 private:
  lucid::SystemConfig config_;
  lucid::Bus& bus_;
  lucid::Channels channels_;
  ctl::RequestIntake& intake_;
  ctl::SupervisorConfig<double> supervisor_config_;
  std::unique_ptr<ctl::Supervisor<double>> supervisor_;
  bool use_estimate_signals_;
  int64_t wait_us_;
  int64_t period_us_;
  int64_t stream_timeout_us_;
  int64_t sample_timeout_us_;
  lucid::StreamGuard stream_;
  int64_t source_id_;
  ctl::Plausibility plausibility_;
  int64_t estimator_id_ = 0;
  int64_t last_estimate_us_ = 0;
  int64_t last_conflict_us_ = 0;
  int64_t implausible_seq_ = -1;
  int64_t estimate_conflicts_ = 0;
  int64_t sample_conflicts_ = 0;
  int64_t rejected_samples_ = 0;
  int64_t rejected_estimates_ = 0;
  int64_t drive_timeouts_ = 0;
  int64_t safe_stop_ticks_ = 0;
  bool sample_lost_ = false;
  int64_t last_poll_us_ = 0;
  int64_t awake_since_us_ = 0;
  int64_t last_answer_us_ = 0;
  std::string last_refusal_text_;
  std::vector<StoredSample> ring_ = std::vector<StoredSample>(kRing);
  std::vector<lucid::estimate_t> est_ring_ = std::vector<lucid::estimate_t>(kRing, [] {
    lucid::estimate_t e{};
    e.seq = -1;
    return e;
  }());
  bool have_estimate_ = false;
  bool pending_ = false;
  int64_t pending_seq_ = 0;
  int64_t pending_arrival_us_ = 0;
  int64_t pending_deadline_us_ = 0;
  bool estimate_lost_ = false;
  bool answered_ = false;
  bool status_due_ = false;
  Cmd last_cmd_{};
  lucid::SeqTracker estimates_;
  int64_t commands_ = 0;
  int64_t saturated_ = 0;
  int64_t no_estimate_ = 0;
  int64_t degraded_ticks_ = 0;
  int64_t fault_ticks_ = 0;
  int64_t transitions_ = 0;
  ctl::Reason last_reason_ = ctl::Reason::kNone;
  std::string transition_text_;
  Request last_request_{};
  bool last_accepted_ = false;
  ctl::Refusal last_refusal_ = ctl::Refusal::kNone;
  lucid::MicrosHistogram compute_us_;
  lucid::MicrosHistogram latency_us_;
};

std::string modes_text(uint32_t mask) {
  std::string out;
  for (const auto m : {ctl::Mode::kFF, ctl::Mode::kFFAcc, ctl::Mode::kFull}) {
    if (mask & ctl::mode_bit(m)) out += std::string(out.empty() ? "" : ", ") + ctl::to_string(m);
  }
  return out.empty() ? "none" : out;
}

}  // namespace

int main(int argc, char** argv) {
  return lucid::run_process("lucid-controller", [&] {
    CLI::App app{
        "lucid-controller: supervisor + transparency controller (feedforward + PI acceleration + PD force\n"
        "feedback). Subscribes SENSOR, ESTIMATE and CONTROLLER_REQUEST; publishes COMMAND and\n"
        "CONTROLLER_STATUS. Starts DISABLED (zero force): arm and run with `lucid request`, or set\n"
        "controller.autostart = true (simulation)."};
    lucid::CommonOptions common;
    lucid::SystemConfig config;
    std::string summary_path;
    lucid::add_common_options(app, common);
    lucid::CliConfig cli_config(app, config, lucid::all_sections());
    app.add_option("--summary", summary_path, "at exit, write loop statistics as JSON to this file");
    lucid::parse_command_line(app, argc, argv);
    cli_config.resolve();
    lucid::setup_logging("controller", common.log_level);
    lucid::install_stop_signals();

    lucid::Bus bus(common.lcm_url);
    const lucid::Channels channels{common.channel_prefix};
    ctl::RequestIntake intake(config, common.lcm_url, channels.controller_request());
    ControllerNode node(config, bus, channels, intake);
    intake.start();
    spdlog::info(
        "m_r = {} kg, K_pa = {}, K_ia = {}, K_pf = {}, K_df = {} s, limit {} N, signals from {}; stable in: {}",
        config.robot.mass_kg, config.controller.kp_acc_kg, config.controller.ki_acc_n_s_per_m,
        config.controller.kp_force, config.controller.kd_force_s, config.actuator.force_limit_n,
        config.controller.signal_source, modes_text(node.stable_modes()));
    if (config.controller.autostart) {
      spdlog::info("autostart: {} as soon as the inputs are healthy", config.controller.mode);
    } else {
      spdlog::info("DISABLED: waiting for requests on {}", channels.controller_request());
    }
    const auto status_period_us = static_cast<int64_t>(1e6 / config.controller.status_rate_hz);
    int64_t next_status_us = lucid::monotonic_us();
    while (!lucid::stop_requested()) {
      node.poll();
      const int64_t now = lucid::monotonic_us();
      if (now >= next_status_us || node.take_status_due()) {
        node.publish_status();
        next_status_us = now + status_period_us;
        bus.report_errors(now);
      }
      // Wake at least every 5 ms: checked requests and the sample timeout need the loop.
      bus.handle_for(node.wait_budget_us(std::clamp<int64_t>(next_status_us - lucid::monotonic_us(), 0, 5000)));
    }
    intake.stop();
    node.publish_status();
    node.log_summary();
    if (!summary_path.empty()) lucid::write_text_file(summary_path, node.summary_json());  // IoError: exit 3
    return 0;
  });
}
