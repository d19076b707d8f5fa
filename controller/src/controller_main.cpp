// SPDX-License-Identifier: MIT
// lucid-controller: the supervisor around the transparency law. Answers every sensor sample
// with one actuator_cmd_t on COMMAND: with its estimate when that arrives within
// controller.estimate_wait_s, otherwise without it (the supervisor then degrades or stops).
// Takes controller_request_t on CONTROLLER_REQUEST and publishes controller_status_t on
// CONTROLLER_STATUS at status_rate_hz, on every mode change and after every request.

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <fstream>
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
#include "lucid/common/histogram.hpp"
#include "lucid/common/process.hpp"
#include "lucid/common/seq_tracker.hpp"
#include "lucid/controller/command_message.hpp"
#include "lucid/controller/setup.hpp"
#include "lucid/controller/supervisor.hpp"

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
                  Status::FAULT_SEQ_GAP == static_cast<int32_t>(ctl::fault::kSeqGap),
              "fault bits of the core and of controller_status_t differ");
static_assert(Status::REASON_ESTIMATE_DIVERGED == static_cast<int8_t>(ctl::Reason::kEstimateDiverged) &&
                  Status::REFUSAL_RUNNING == static_cast<int8_t>(ctl::Refusal::kRunning) &&
                  Request::KIND_SET_FORCE_TARGET == static_cast<int8_t>(ctl::RequestKind::kSetForceTarget),
              "reason, refusal or request codes of the core and of the messages differ");

class ControllerNode {
 public:
  ControllerNode(const lucid::SystemConfig& c, lucid::Bus& bus, const lucid::Channels& channels)
      : config_(c),
        bus_(bus),
        channels_(channels),
        supervisor_config_(ctl::supervisor_config(c)),
        supervisor_(std::make_unique<ctl::Supervisor<double>>(supervisor_config_)),
        use_estimate_signals_(c.controller.signal_source == "estimate"),
        wait_us_(static_cast<int64_t>(c.controller.estimate_wait_s * 1e6)),
        period_us_(static_cast<int64_t>(1e6 / c.loop.rate_hz)) {
    bus_.subscribe<lucid::sensor_sample_t>(channels_.sensor(),
                                           [this](const lucid::sensor_sample_t& s) { on_sample(s); });
    bus_.subscribe<lucid::estimate_t>(channels_.estimate(), [this](const lucid::estimate_t& e) { on_estimate(e); });
    bus_.subscribe<Request>(channels_.controller_request(), [this](const Request& r) { on_request(r); });
  }

  [[nodiscard]] uint32_t stable_modes() const { return supervisor_config_.stable_modes; }

  /// Answers a sample whose estimate did not come in time. Call from the loop.
  void poll() {
    if (pending_ && lucid::monotonic_us() >= pending_deadline_us_) {
      pending_ = false;
      estimate_lost_ = true;  // until one catches up, do not wait again
      answer(ring_[slot(pending_seq_)], pending_arrival_us_);
    }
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
    st.samples = samples_.received();
    st.estimates = estimates_.received();
    st.commands = commands_;
    st.seq_gaps = samples_.lost();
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
    st.refusal_text = last_request_.request_id != 0 ? ctl::to_string(last_refusal_) : "";
    bus_.publish(channels_.controller_status(), st);
  }

  [[nodiscard]] std::string summary_json() const {
    return fmt::format(
        "{{\n  \"mode\": {},\n  \"faults\": {},\n  \"degraded\": {},\n  \"transitions\": {},\n"
        "  \"commands\": {},\n  \"samples\": {},\n  \"samples_lost\": {},\n"
        "  \"estimates\": {},\n  \"estimates_lost\": {},\n  \"answered_without_estimate\": {},\n"
        "  \"degraded_ticks\": {},\n  \"fault_ticks\": {},\n"
        "  \"saturated\": {},\n  \"safe_stops\": {},\n  \"compute_us_p50\": {},\n  \"compute_us_p99\": {},\n"
        "  \"compute_us_max\": {},\n  \"latency_us_p50\": {},\n  \"latency_us_p99\": {},\n  \"latency_us_max\": {},\n"
        "  \"deadline_misses\": {},\n  \"period_us\": {}\n}}\n",
        static_cast<int>(supervisor_->mode()), supervisor_->faults(), supervisor_->degraded() ? 1 : 0, transitions_,
        commands_, samples_.received(), samples_.lost(), estimates_.received(), estimates_.lost(), no_estimate_,
        degraded_ticks_, fault_ticks_, saturated_, fault_ticks_, compute_us_.quantile(0.5), compute_us_.quantile(0.99),
        compute_us_.max(), latency_us_.quantile(0.5), latency_us_.quantile(0.99), latency_us_.max(),
        latency_us_.count_above(period_us_), period_us_);
  }

  void log_summary() const {
    spdlog::info(
        "stopped in {}: {} commands, {} samples ({} lost), {} estimates ({} lost), {} answered without an "
        "estimate, {} degraded, {} in fault, {} saturated, {} mode changes; latency p50 {} us p99 {} us max {} "
        "us, {} over one period; {} handler errors",
        ctl::to_string(supervisor_->mode()), commands_, samples_.received(), samples_.lost(), estimates_.received(),
        estimates_.lost(), no_estimate_, degraded_ticks_, fault_ticks_, saturated_, transitions_,
        latency_us_.quantile(0.5), latency_us_.quantile(0.99), latency_us_.max(), latency_us_.count_above(period_us_),
        bus_.handler_errors());
  }

 private:
  static constexpr std::size_t kRing = 8192;  // 1.6 s of samples/estimates: a backlog still matches
  static std::size_t slot(int64_t seq) { return static_cast<std::size_t>(seq) % kRing; }

  struct StoredSample {
    lucid::sensor_sample_t sample{};
    int64_t arrival_wall_us = 0;
    int64_t seq_gap = 0;
  };

  void restart_stream() {
    // The sample source restarted (seq 0 again): a new experiment. Forget the old stream and
    // start the supervisor afresh (DISABLED; autostart again if configured).
    samples_ = lucid::SeqTracker{};
    estimates_ = lucid::SeqTracker{};
    pending_ = false;
    estimate_lost_ = false;
    have_estimate_ = false;
    answered_ = false;
    last_cmd_ = Cmd{};
    supervisor_ = std::make_unique<ctl::Supervisor<double>>(supervisor_config_);
    spdlog::warn("sensor seq restarted at 0: new stream, supervisor reset to DISABLED");
  }

  void on_sample(const lucid::sensor_sample_t& s) {
    const int64_t arrival_us = lucid::monotonic_us();
    if (s.seq == 0 && samples_.started() && samples_.last() > 0) restart_stream();
    const int64_t lost_before = samples_.lost();
    const auto r = samples_.observe(s.seq);
    if (r == lucid::SeqTracker::Result::kDuplicate) {
      if (answered_ && last_cmd_.seq == s.seq) republish();  // a lockstep retry: same answer again
      return;
    }
    if (r == lucid::SeqTracker::Result::kOutOfOrder) return;
    if (pending_) {  // the previous sample is still waiting: answer it now, its estimate is late
      pending_ = false;
      estimate_lost_ = true;
      answer(ring_[slot(pending_seq_)], pending_arrival_us_);
    }
    StoredSample& stored = ring_[slot(s.seq)];
    stored.sample = s;
    stored.arrival_wall_us = lucid::wall_utime();
    stored.seq_gap = samples_.lost() - lost_before;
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
    if (e.seq == 0 && estimates_.started() && estimates_.last() > 0) estimates_ = lucid::SeqTracker{};
    const auto r = estimates_.observe(e.seq);
    if (r == lucid::SeqTracker::Result::kDuplicate) {
      if (answered_ && last_cmd_.seq == e.seq) republish();
      return;
    }
    if (r == lucid::SeqTracker::Result::kOutOfOrder) return;
    est_ring_[slot(e.seq)] = e;
    have_estimate_ = true;
    if (samples_.started() && e.seq >= samples_.last()) estimate_lost_ = false;  // caught up
    if (pending_ && pending_seq_ == e.seq) {
      pending_ = false;
      answer(ring_[slot(e.seq)], arrival_us);
    }
  }

  void on_request(const Request& r) {
    ctl::RequestIn<double> in{};
    in.kind = static_cast<ctl::RequestKind>(r.kind);
    in.session = r.session_id;
    in.mode = static_cast<ctl::Mode>(r.mode);
    in.gains = {r.robot_mass_kg, r.kp_acc_kg, r.ki_acc_n_s_per_m, r.kp_force, r.kd_force_s};
    in.f_des_n = r.f_des_n;
    ctl::RequestOut out{false, ctl::Refusal::kBadValue};
    if (r.kind < Request::KIND_ARM || r.kind > Request::KIND_SET_FORCE_TARGET) {
      spdlog::warn("request {} from session {}: kind {} is not one of 1..6", r.request_id, r.session_id,
                   static_cast<int>(r.kind));
    } else {
      if (in.kind == ctl::RequestKind::kSetGains) {
        // Not a hot path: the stability analysis runs here, between ticks.
        in.stable_modes = std::isfinite(r.kp_force) ? ctl::stable_modes(config_, in.gains) : 0U;
      }
      const ctl::Mode before = supervisor_->mode();
      out = supervisor_->request(in);
      spdlog::info("request {} (kind {}) from session {}: {}{}", r.request_id, static_cast<int>(r.kind), r.session_id,
                   out.accepted ? "accepted" : "refused: ", out.accepted ? "" : ctl::to_string(out.refusal));
      if (out.accepted && supervisor_->mode() != before) {
        note_transition(before, supervisor_->mode(), supervisor_->degraded(), ctl::Reason::kRequest);
      }
    }
    last_request_ = r;
    last_accepted_ = out.accepted;
    last_refusal_ = out.refusal;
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
    // The freshest estimate at or before this sample.
    const lucid::estimate_t* e = nullptr;
    if (have_estimate_) {
      const lucid::estimate_t& same = est_ring_[slot(s.seq)];
      if (same.seq == s.seq) {
        e = &same;
      } else if (estimates_.last() <= s.seq) {
        e = &est_ring_[slot(estimates_.last())];
      }
    }
    const int64_t age_ticks = e != nullptr ? s.seq - e->seq : -1;
    const ctl::TickInput<double> in =
        ctl::tick_input(s, e, age_ticks, config_.controller.max_estimate_age_ticks, use_estimate_signals_,
                        static_cast<double>(stored.arrival_wall_us - s.sample_utime) * 1e-6, stored.seq_gap);
    if (in.estimate != ctl::EstimateHealth::kOk) ++no_estimate_;
    const ctl::TickOutput<double> out = supervisor_->step(in);
    if (out.transition != ctl::Reason::kNone) {
      note_transition(out.previous_mode, out.mode, out.degraded, out.transition);
      status_due_ = true;
    }
    const ctl::Command<double>& c = out.command;
    Cmd& cmd = last_cmd_;
    ctl::fill_command(out, s, in.estimate != ctl::EstimateHealth::kOk, cmd);
    cmd.utime = lucid::wall_utime();
    bus_.publish(channels_.command(), cmd);
    answered_ = true;
    ++commands_;
    if (c.flags & ctl::flag::kSaturated) ++saturated_;
    if (out.mode == ctl::Mode::kFault) ++fault_ticks_;
    if (out.degraded) ++degraded_ticks_;
    compute_us_.record(lucid::monotonic_us() - arrival_us);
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
  ctl::SupervisorConfig<double> supervisor_config_;
  std::unique_ptr<ctl::Supervisor<double>> supervisor_;
  bool use_estimate_signals_;
  int64_t wait_us_;
  int64_t period_us_;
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
  lucid::SeqTracker samples_;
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
    ControllerNode node(config, bus, channels);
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
      }
      bus.handle_for(node.wait_budget_us(std::max<int64_t>(0, next_status_us - lucid::monotonic_us())));
    }
    node.publish_status();
    node.log_summary();
    if (!summary_path.empty()) {
      std::ofstream out(summary_path);
      out << node.summary_json();
      if (!out) throw lucid::ConfigError("--summary: cannot write '" + summary_path + "'");
    }
    return 0;
  });
}
