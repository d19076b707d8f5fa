// SPDX-License-Identifier: MIT
// lucid-controller: answers every estimate (matched to its sensor sample by seq) with one
// actuator_cmd_t on COMMAND, computed by the thesis's transparency law; publishes
// controller_status_t on CONTROLLER_STATUS.

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <array>
#include <fstream>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/controller_status_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <vector>

#include "lucid/common/bus.hpp"
#include "lucid/common/config.hpp"
#include "lucid/common/histogram.hpp"
#include "lucid/common/process.hpp"
#include "lucid/common/seq_tracker.hpp"
#include "lucid/controller/control_law.hpp"

namespace {

namespace law = lucid::controller;
static_assert(lucid::actuator_cmd_t::FLAG_SATURATED == static_cast<int32_t>(law::flag::kSaturated) &&
                  lucid::actuator_cmd_t::FLAG_SLEW_LIMITED == static_cast<int32_t>(law::flag::kSlewLimited) &&
                  lucid::actuator_cmd_t::FLAG_SAFE_STOP == static_cast<int32_t>(law::flag::kSafeStop),
              "command flags of the core and of actuator_cmd_t differ");

struct ModeSpec {
  int8_t mode;
  law::Terms terms;
  bool zero_force;
};

ModeSpec mode_from_name(const std::string& name) {
  if (name == "disabled") return {lucid::actuator_cmd_t::MODE_DISABLED, {false, false, false}, true};
  if (name == "ff") return {lucid::actuator_cmd_t::MODE_FF, {true, false, false}, false};
  if (name == "ff_acc") return {lucid::actuator_cmd_t::MODE_FF_ACC, {true, true, false}, false};
  if (name == "full") return {lucid::actuator_cmd_t::MODE_FULL, {true, true, true}, false};
  throw lucid::ConfigError("controller.mode: '" + name + "' is not allowed, one of: disabled, ff, ff_acc, full");
}

class ControllerNode {
 public:
  ControllerNode(const lucid::SystemConfig& c, lucid::Bus& bus, const lucid::Channels& channels)
      : bus_(bus),
        channels_(channels),
        mode_(mode_from_name(c.controller.mode)),
        gains_{c.robot.mass_kg, c.controller.kp_acc_kg, c.controller.ki_acc_n_s_per_m, c.controller.kp_force,
               c.controller.kd_force_s},
        limits_{c.actuator.force_limit_n, c.controller.slew_rate_n_per_s},
        use_estimate_signals_(c.controller.signal_source == "estimate"),
        period_s_(1.0 / c.loop.rate_hz),
        period_us_(static_cast<int64_t>(1e6 / c.loop.rate_hz)) {
    bus_.subscribe<lucid::sensor_sample_t>(channels_.sensor(),
                                           [this](const lucid::sensor_sample_t& s) { on_sample(s); });
    bus_.subscribe<lucid::estimate_t>(channels_.estimate(), [this](const lucid::estimate_t& e) { on_estimate(e); });
  }

  void publish_status() {
    lucid::controller_status_t st{};
    st.utime = lucid::wall_utime();
    st.mode = mode_.mode;
    st.faults = faults_;
    st.robot_mass_kg = gains_.robot_mass_kg;
    st.kp_acc_kg = gains_.kp_acc_kg;
    st.ki_acc_n_s_per_m = gains_.ki_acc_n_s_per_m;
    st.kp_force = gains_.kp_force;
    st.kd_force_s = gains_.kd_force_s;
    st.force_limit_n = limits_.force_limit_n;
    st.samples = samples_.received();
    st.estimates = estimates_.received();
    st.commands = commands_;
    st.seq_gaps = samples_.lost();
    st.saturated = saturated_;
    st.last_seq = last_cmd_.seq;
    st.compute_us_p50 = compute_us_.quantile(0.5);
    st.compute_us_max = static_cast<double>(compute_us_.max());
    st.latency_us_p50 = latency_us_.quantile(0.5);
    st.latency_us_p99 = latency_us_.quantile(0.99);
    st.latency_us_max = static_cast<double>(latency_us_.max());
    st.deadline_misses = latency_us_.count_above(period_us_);
    bus_.publish(channels_.controller_status(), st);
  }

  [[nodiscard]] std::string summary_json() const {
    return fmt::format(
        "{{\n  \"mode\": {},\n  \"commands\": {},\n  \"samples\": {},\n  \"samples_lost\": {},\n"
        "  \"estimates\": {},\n  \"estimates_lost\": {},\n  \"estimates_without_sample\": {},\n"
        "  \"saturated\": {},\n  \"safe_stops\": {},\n  \"compute_us_p50\": {},\n  \"compute_us_max\": {},\n"
        "  \"latency_us_p50\": {},\n  \"latency_us_p99\": {},\n  \"latency_us_max\": {},\n"
        "  \"deadline_misses\": {},\n  \"period_us\": {}\n}}\n",
        static_cast<int>(mode_.mode), commands_, samples_.received(), samples_.lost(), estimates_.received(),
        estimates_.lost(), unmatched_, saturated_, safe_stops_, compute_us_.quantile(0.5), compute_us_.max(),
        latency_us_.quantile(0.5), latency_us_.quantile(0.99), latency_us_.max(), latency_us_.count_above(period_us_),
        period_us_);
  }

  void log_summary() const {
    spdlog::info(
        "stopped: {} commands, {} samples ({} lost), {} estimates ({} lost), {} without a sample, "
        "{} saturated, {} safe stops; latency p50 {} us p99 {} us max {} us, {} over one period; "
        "{} handler errors",
        commands_, samples_.received(), samples_.lost(), estimates_.received(), estimates_.lost(), unmatched_,
        saturated_, safe_stops_, latency_us_.quantile(0.5), latency_us_.quantile(0.99), latency_us_.max(),
        latency_us_.count_above(period_us_), bus_.handler_errors());
  }

 private:
  static constexpr std::size_t kRing = 8192;  // 1.6 s of samples: an estimator backlog still matches

  void on_sample(const lucid::sensor_sample_t& s) {
    if (s.seq == 0 && samples_.started() && samples_.last() > 0) {
      // The sample source restarted: a new stream, so forget the old one's seqs.
      samples_ = lucid::SeqTracker{};
      estimates_ = lucid::SeqTracker{};
      pending_valid_ = false;
      last_cmd_ = lucid::actuator_cmd_t{};
      commands_ = 0;
    }
    const auto r = samples_.observe(s.seq);
    if (r == lucid::SeqTracker::Result::kDuplicate || r == lucid::SeqTracker::Result::kOutOfOrder) return;
    ring_[static_cast<std::size_t>(s.seq) % kRing] = s;
    // The estimate may have arrived first (different publishers): answer it now.
    if (pending_valid_ && pending_.seq == s.seq) {
      pending_valid_ = false;
      answer(pending_, s, pending_arrival_us_);
    }
  }

  void on_estimate(const lucid::estimate_t& e) {
    const int64_t arrival_us = lucid::monotonic_us();
    if (e.seq == 0 && estimates_.started() && estimates_.last() > 0) estimates_ = lucid::SeqTracker{};
    const auto r = estimates_.observe(e.seq);
    if (r == lucid::SeqTracker::Result::kDuplicate) {
      if (commands_ > 0 && last_cmd_.seq == e.seq) {  // a lockstep retry: same answer again
        last_cmd_.utime = lucid::wall_utime();
        bus_.publish(channels_.command(), last_cmd_);
      }
      return;
    }
    if (r == lucid::SeqTracker::Result::kOutOfOrder) return;
    const lucid::sensor_sample_t& s = ring_[static_cast<std::size_t>(e.seq) % kRing];
    if (samples_.started() && s.seq == e.seq) {
      answer(e, s, arrival_us);
    } else {
      if (pending_valid_) ++unmatched_;  // the older pending estimate never found its sample
      pending_ = e;
      pending_valid_ = true;
      pending_arrival_us_ = arrival_us;
    }
  }

  void answer(const lucid::estimate_t& e, const lucid::sensor_sample_t& s, int64_t arrival_us) {
    law::Inputs<double> in{};
    if (use_estimate_signals_) {
      in = {e.xdd_h, e.xdd_r, e.xd_h, e.xd_r, e.f_i, e.fd_i, 0.0, 0.0};
    } else {
      in = {s.xdd_h, s.xdd_r, s.xd_h, s.xd_r, e.f_i, e.fd_i, 0.0, 0.0};
    }
    law::Command<double> c{};
    if (!mode_.zero_force) c = law::compute(gains_, mode_.terms, limits_, in, last_cmd_.f_r, period_s_);
    if (c.flags & law::flag::kSafeStop) {
      faults_ |= lucid::controller_status_t::FAULT_NAN_INPUT;
      ++safe_stops_;
    }
    if (c.flags & law::flag::kSaturated) ++saturated_;
    lucid::actuator_cmd_t& cmd = last_cmd_;
    cmd.sample_utime = s.sample_utime;
    cmd.seq = s.seq;
    cmd.f_r = c.f_r;
    cmd.f_ff = c.f_ff;
    cmd.f_fb_acc = c.f_fb_acc;
    cmd.f_fb_force = c.f_fb_force;
    cmd.f_unlimited = c.f_unlimited;
    cmd.mode = mode_.mode;
    cmd.flags = static_cast<int32_t>(c.flags);
    cmd.utime = lucid::wall_utime();
    bus_.publish(channels_.command(), cmd);
    ++commands_;
    compute_us_.record(lucid::monotonic_us() - arrival_us);
    latency_us_.record(cmd.utime - s.sample_utime);
  }

  lucid::Bus& bus_;
  lucid::Channels channels_;
  ModeSpec mode_;
  law::Gains<double> gains_;
  law::Limits<double> limits_;
  bool use_estimate_signals_;
  double period_s_;
  int64_t period_us_;
  std::vector<lucid::sensor_sample_t> ring_ = std::vector<lucid::sensor_sample_t>(kRing);
  lucid::estimate_t pending_{};
  bool pending_valid_ = false;
  int64_t pending_arrival_us_ = 0;
  lucid::actuator_cmd_t last_cmd_{};
  lucid::SeqTracker samples_;
  lucid::SeqTracker estimates_;
  int64_t commands_ = 0;
  int64_t saturated_ = 0;
  int64_t safe_stops_ = 0;
  int64_t unmatched_ = 0;
  int32_t faults_ = 0;
  lucid::MicrosHistogram compute_us_;
  lucid::MicrosHistogram latency_us_;
};

}  // namespace

int main(int argc, char** argv) {
  return lucid::run_process("lucid-controller", [&] {
    CLI::App app{
        "lucid-controller: transparency controller (feedforward + PI acceleration + PD force feedback).\n"
        "Subscribes SENSOR and ESTIMATE, publishes COMMAND and CONTROLLER_STATUS."};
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
    spdlog::info("mode {}, m_r = {} kg, K_pa = {}, K_ia = {}, K_pf = {}, K_df = {} s, limit {} N, signals from {}",
                 config.controller.mode, config.robot.mass_kg, config.controller.kp_acc_kg,
                 config.controller.ki_acc_n_s_per_m, config.controller.kp_force, config.controller.kd_force_s,
                 config.actuator.force_limit_n, config.controller.signal_source);
    const auto status_period_us = static_cast<int64_t>(1e6 / config.controller.status_rate_hz);
    int64_t next_status_us = lucid::monotonic_us();
    while (!lucid::stop_requested()) {
      const int64_t now = lucid::monotonic_us();
      if (now >= next_status_us) {
        node.publish_status();
        next_status_us = now + status_period_us;
      }
      bus.handle_for(std::max<int64_t>(0, next_status_us - lucid::monotonic_us()));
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
