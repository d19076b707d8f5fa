// SPDX-License-Identifier: MIT
// lucid-plant-sim: the simulated bench. Publishes sensor_sample_t (SENSOR) and sim_truth_t
// (SIM_TRUTH) every tick and applies actuator_cmd_t (COMMAND).
//   --clock realtime: ticks at loop.rate_hz on the wall clock; the command answering sample k
//                     acts from tick k+1 (one tick of transport delay, as on the bench).
//   --clock lockstep: tick k+1 only after the command for sample k (or a counted timeout);
//                     deterministic and as fast as the loop. Lost messages are retried; the
//                     estimator and controller answer duplicates from their caches.
// Commands pass lucid::CommandGate exactly as the hardware bridge and the board will apply them
// (docs/SAFETY.md): only this plant's stream, only seqs it has published, never stale, one
// controller at a time, clamped to actuator.force_limit_n.
// At the end it prints (and with --summary writes as JSON) ground-truth metrics.

#include <spdlog/spdlog.h>
#include <sys/prctl.h>
#include <CLI/CLI.hpp>

#include <cmath>
#include <limits>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <lucid/sim_truth_t.hpp>
#include <vector>

#include "lucid/common/bus.hpp"
#include "lucid/common/command_gate.hpp"
#include "lucid/common/config.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/common/process.hpp"
#include "lucid/common/seq_tracker.hpp"
#include "lucid/plant_sim/sample_message.hpp"
#include "lucid/plant_sim/sim_setup.hpp"

namespace {

using lucid::plant_sim::Simulation;

struct Metrics {
  int64_t ticks = 0;
  int64_t metric_ticks = 0;  // ticks at or after plant_sim.metrics_start_s: the force metrics cover these
  double sum_f_i_sq = 0.0;
  double sum_f_h_sq = 0.0;
  double max_abs_f_i = 0.0;
  int64_t estimates_matched = 0;
  int64_t estimates_scored = 0;  // matched and at or after metrics_start_s
  double sum_est_err_sq = 0.0;
  double max_abs_est_err = 0.0;
  int64_t commands_late = 0;        // realtime: the command for the previous sample had not arrived
  int64_t lockstep_timeouts = 0;    // lockstep: no command within the timeout
  int64_t retries = 0;              // lockstep: samples re-sent
  int64_t watchdog_zero_ticks = 0;  // ticks the drive applied zero force for want of a command
  int64_t overruns = 0;             // realtime: a tick started more than one period late
  int64_t stalls = 0;               // realtime: the simulator was not scheduled for > kStallUs
  double stalled_s = 0.0;           // total simulated-time pause for stalls, s
};

class PlantNode {
 public:
  PlantNode(const lucid::SystemConfig& c, lucid::Bus& bus, const lucid::Channels& ch)
      : config_(c),
        bus_(bus),
        channels_(ch),
        sim_(lucid::plant_sim::simulation_params(c)),
        truth_f_i_(kTruthRing, std::nan("")),
        stream_id_(lucid::new_random_id()),
        gate_(stream_id_, std::max<int64_t>(1, std::llround(c.actuator.command_timeout_s * c.loop.rate_hz)),
              std::llround(c.loop.stream_timeout_s * c.loop.rate_hz), c.actuator.force_limit_n) {
    bus_.subscribe<lucid::actuator_cmd_t>(ch.command(), [this](const lucid::actuator_cmd_t& m) { on_command(m); });
    bus_.subscribe<lucid::estimate_t>(ch.estimate(), [this](const lucid::estimate_t& m) { on_estimate(m); });
  }

  int run() {
    const double rate = config_.loop.rate_hz;
    const int64_t total = config_.plant_sim.duration_s > 0 ? std::llround(config_.plant_sim.duration_s * rate) : -1;
    const bool lockstep = config_.plant_sim.clock == "lockstep";
    const auto period_us = 1e6 / rate;

    publish_tick();
    if (!wait_for_command(0, config_.plant_sim.startup_timeout_s, /*retry_s=*/0.05)) {
      if (lucid::stop_requested()) return 0;
      if (config_.plant_sim.startup_timeout_s > 0) {
        spdlog::error(
            "no command answered the first sample within {} s: are lucid-estimator and "
            "lucid-controller running on {} with channel prefix '{}'?",
            config_.plant_sim.startup_timeout_s, bus_.url(), channels_.prefix);
        return 1;
      }
    }
    spdlog::info("started ({} clock)", config_.plant_sim.clock);
    const int64_t start_us = lucid::monotonic_us();
    int64_t anchor_us = start_us;
    int64_t anchor_tick = 0;
    sim_.advance(command_for(0));
    while (!lucid::stop_requested() && (total < 0 || sim_.seq() < total)) {
      const int64_t k = sim_.seq();
      report(lucid::monotonic_us());
      if (lockstep) {
        publish_tick();
        if (!wait_for_command(k, config_.plant_sim.lockstep_timeout_s, /*retry_s=*/0.02)) {
          if (lucid::stop_requested()) break;
          ++metrics_.lockstep_timeouts;
        }
        sim_.advance(command_for(k));
      } else {
        const int64_t deadline =
            anchor_us + static_cast<int64_t>(std::llround(static_cast<double>(k - anchor_tick) * period_us));
        for (int64_t now = lucid::monotonic_us(); now < deadline && !lucid::stop_requested();
             now = lucid::monotonic_us()) {
          bus_.handle_for(deadline - now);
        }
        const int64_t late_us = lucid::monotonic_us() - deadline;
        if (late_us > static_cast<int64_t>(period_us)) ++metrics_.overruns;
        if (late_us > kStallUs) {
          // The simulator itself was not scheduled (a VM or a loaded host): pause simulated
          // time instead of bursting through the missed ticks, and report it.
          ++metrics_.stalls;
          metrics_.stalled_s += static_cast<double>(late_us) * 1e-6;
          anchor_us = lucid::monotonic_us();
          anchor_tick = k;
        }
        bus_.handle_for(0);
        // The command in effect over [t_k, t_k+1] is the newest one that has arrived by t_k.
        if (gate_.latest_seq() < k - 1) ++metrics_.commands_late;
        const double f = command_for(k - 1);
        publish_tick();
        sim_.advance(f);
      }
    }
    // Let the last estimates arrive before the metrics are final.
    const int64_t drain_until = lucid::monotonic_us() + 100000;
    while (lucid::monotonic_us() < drain_until) bus_.handle_for(drain_until - lucid::monotonic_us());
    const double wall_s = static_cast<double>(lucid::monotonic_us() - start_us) * 1e-6;
    spdlog::info("{} ticks ({:.3f} s simulated) in {:.3f} s wall clock", metrics_.ticks,
                 static_cast<double>(metrics_.ticks) / rate, wall_s);
    return 0;
  }

  [[nodiscard]] std::string summary_json() const {
    const auto& m = metrics_;
    const double n = static_cast<double>(std::max<int64_t>(m.metric_ticks, 1));
    const double ne = static_cast<double>(std::max<int64_t>(m.estimates_scored, 1));
    const auto num = [](double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : std::string("null"); };
    return fmt::format(
        "{{\n  \"clock\": \"{}\",\n  \"seed\": {},\n  \"controller_mode_seen\": {},\n  \"ticks\": {},\n"
        "  \"duration_s\": {},\n  \"metrics_start_s\": {},\n  \"rms_f_i_n\": {},\n  \"max_abs_f_i_n\": {},\n  "
        "\"rms_f_h_n\": {},\n"
        "  \"estimates_matched\": {},\n  \"estimates_missing\": {},\n  \"estimate_rmse_n\": {},\n"
        "  \"estimate_max_abs_error_n\": {},\n  \"commands_received\": {},\n  \"command_seq_gaps\": {},\n"
        "  \"commands_late\": {},\n  \"lockstep_timeouts\": {},\n  \"lockstep_retries\": {},\n"
        "  \"watchdog_zero_ticks\": {},\n  \"overruns\": {},\n  \"stalls\": {},\n  \"stalled_s\": {},\n"
        "  \"stream_id\": {},\n  \"commands_rejected\": {},\n  \"commands_rejected_by_reason\": {{{}}},\n"
        "  \"decode_errors\": {}\n}}\n",
        config_.plant_sim.clock, config_.plant_sim.seed, static_cast<int>(last_mode_), m.ticks,
        num(static_cast<double>(m.ticks) / config_.loop.rate_hz), num(config_.plant_sim.metrics_start_s),
        num(std::sqrt(m.sum_f_i_sq / n)), num(m.max_abs_f_i), num(std::sqrt(m.sum_f_h_sq / n)), m.estimates_matched,
        m.ticks - m.estimates_matched, m.estimates_scored ? num(std::sqrt(m.sum_est_err_sq / ne)) : "null",
        num(m.max_abs_est_err), commands_.received(), commands_.lost(), m.commands_late, m.lockstep_timeouts, m.retries,
        m.watchdog_zero_ticks, m.overruns, m.stalls, num(m.stalled_s), stream_id_, gate_.rejected(), rejections_json(),
        bus_.decode_errors());
  }

  /// Warns (at most once a second) about refused commands. Call from the loop.
  void report(int64_t now_us) {
    if (now_us - last_report_us_ < 1000000) return;
    last_report_us_ = now_us;
    bus_.report_errors(now_us);
    if (gate_.rejected() == reported_rejected_) return;
    std::string why;
    for (int i = 0; i < lucid::CommandGate::kVerdicts; ++i) {
      const auto v = static_cast<lucid::CommandGate::Verdict>(i);
      if (v == lucid::CommandGate::Verdict::kAccepted || v == lucid::CommandGate::Verdict::kDuplicate) continue;
      if (gate_.count(v) > 0)
        why += fmt::format("{}{} {}", why.empty() ? "" : ", ", gate_.count(v), lucid::CommandGate::to_string(v));
    }
    spdlog::warn("{} commands refused since the last report (in all: {}); the drive applied none of them",
                 gate_.rejected() - reported_rejected_, why);
    reported_rejected_ = gate_.rejected();
  }

 private:
  static constexpr std::size_t kTruthRing = 1U << 16;
  static constexpr int64_t kStallUs = 1000;

  [[nodiscard]] std::string rejections_json() const {
    std::string out;
    for (int i = 0; i < lucid::CommandGate::kVerdicts; ++i) {
      const auto v = static_cast<lucid::CommandGate::Verdict>(i);
      if (v == lucid::CommandGate::Verdict::kAccepted || v == lucid::CommandGate::Verdict::kDuplicate) continue;
      out += fmt::format("{}\"{}\": {}", out.empty() ? "" : ", ", lucid::CommandGate::to_string(v), gate_.count(v));
    }
    return out;
  }

  void on_command(const lucid::actuator_cmd_t& c) {
    const auto v = gate_.offer(c.stream_id, c.source_id, c.seq, c.f_r);
    if (v != lucid::CommandGate::Verdict::kAccepted) {
      if (v != lucid::CommandGate::Verdict::kDuplicate) rejected_since_sample_ = true;
      return;
    }
    static_cast<void>(commands_.observe(c.seq));
    last_mode_ = c.mode;
  }

  void on_estimate(const lucid::estimate_t& e) {
    const auto r = estimates_.observe(e.seq);
    if (r == lucid::SeqTracker::Result::kDuplicate || r == lucid::SeqTracker::Result::kOutOfOrder) return;
    if (e.seq < 0 || e.seq >= sim_.seq() + 1 || sim_.seq() - e.seq >= static_cast<int64_t>(kTruthRing)) return;
    const double truth = truth_f_i_[static_cast<std::size_t>(e.seq) % kTruthRing];
    if (!std::isfinite(truth)) return;
    const double err = e.f_i - truth;
    ++metrics_.estimates_matched;
    if (static_cast<double>(e.seq) / config_.loop.rate_hz < config_.plant_sim.metrics_start_s) return;
    ++metrics_.estimates_scored;
    metrics_.sum_est_err_sq += std::isfinite(err) ? err * err : 0.0;
    metrics_.max_abs_est_err = std::max(metrics_.max_abs_est_err,
                                        std::isfinite(err) ? std::fabs(err) : std::numeric_limits<double>::infinity());
  }

  // Force the drive applies over the next interval, answering sample `seq`.
  double command_for(int64_t seq) {
    const lucid::CommandGate::Applied a = gate_.force_for(seq);
    drive_timeout_ = a.timeout;
    if (a.timeout) ++metrics_.watchdog_zero_ticks;
    return a.f_r_n;
  }

  bool wait_for_command(int64_t seq, double timeout_s, double retry_s) {
    const int64_t start = lucid::monotonic_us();
    const auto timeout_us = static_cast<int64_t>(timeout_s * 1e6);
    const auto retry_us = static_cast<int64_t>(retry_s * 1e6);
    int64_t next_retry = start + retry_us;
    while (gate_.latest_seq() < seq && !lucid::stop_requested()) {
      const int64_t now = lucid::monotonic_us();
      if (now - start >= timeout_us) return false;
      if (now >= next_retry) {
        bus_.publish(channels_.sensor(), last_sample_);
        bus_.publish(channels_.sim_truth(), last_truth_);
        ++metrics_.retries;
        next_retry = now + retry_us;
      }
      bus_.handle_for(std::min(next_retry, start + timeout_us) - now);
    }
    return gate_.latest_seq() >= seq;
  }

  void publish_tick() {
    const auto m = sim_.measure();
    const auto t = sim_.truth();
    const int64_t now = lucid::wall_utime();
    lucid::sensor_sample_t& s = last_sample_;
    s.utime = now;
    s.sample_utime = now;
    s.seq = t.seq;
    s.stream_id = stream_id_;
    s.drive = (drive_timeout_ ? lucid::sensor_sample_t::DRIVE_TIMEOUT : 0) |
              (rejected_since_sample_ ? lucid::sensor_sample_t::DRIVE_REJECTED : 0) |
              (gate_.conflict_recent(t.seq) ? lucid::sensor_sample_t::DRIVE_CONFLICT : 0);
    rejected_since_sample_ = false;
    lucid::plant_sim::fill_sample(m, s);
    lucid::sim_truth_t& tr = last_truth_;
    tr.utime = now;
    tr.sample_utime = now;
    tr.seq = t.seq;
    tr.x_r = t.state.x_r;
    tr.xd_r = t.state.xd_r;
    tr.xdd_r = t.out.xdd_r;
    tr.x_h = t.state.x_h;
    tr.xd_h = t.state.xd_h;
    tr.xdd_h = t.out.xdd_h;
    tr.f_i = t.out.f_i;
    tr.f_h = t.f_h;
    tr.f_r_applied = t.out.f_r;
    tr.f_r_commanded = t.f_cmd;
    tr.commands_late = metrics_.commands_late + metrics_.lockstep_timeouts;
    truth_f_i_[static_cast<std::size_t>(t.seq) % kTruthRing] = t.out.f_i;
    ++metrics_.ticks;
    if (t.t_s >= config_.plant_sim.metrics_start_s) {
      ++metrics_.metric_ticks;
      metrics_.sum_f_i_sq += t.out.f_i * t.out.f_i;
      metrics_.sum_f_h_sq += t.f_h * t.f_h;
      metrics_.max_abs_f_i = std::max(metrics_.max_abs_f_i, std::fabs(t.out.f_i));
    }
    gate_.published(t.seq);
    bus_.publish(channels_.sensor(), s);
    bus_.publish(channels_.sim_truth(), tr);
  }

  const lucid::SystemConfig& config_;
  lucid::Bus& bus_;
  lucid::Channels channels_;
  Simulation sim_;
  std::vector<double> truth_f_i_;
  int64_t stream_id_;
  lucid::CommandGate gate_;
  bool drive_timeout_ = false;
  bool rejected_since_sample_ = false;
  int64_t last_report_us_ = 0;
  int64_t reported_rejected_ = 0;
  int8_t last_mode_ = -1;
  lucid::sensor_sample_t last_sample_{};
  lucid::sim_truth_t last_truth_{};
  lucid::SeqTracker commands_;
  lucid::SeqTracker estimates_;
  Metrics metrics_;
};

}  // namespace

int main(int argc, char** argv) {
  return lucid::run_process("lucid-plant-sim", [&] {
    CLI::App app{
        "lucid-plant-sim: simulated two-mass bench (plant, human force, sensors, actuator).\n"
        "Publishes SENSOR and SIM_TRUTH, applies COMMAND."};
    lucid::CommonOptions common;
    lucid::SystemConfig config;
    std::string summary_path;
    lucid::add_common_options(app, common);
    lucid::CliConfig cli_config(app, config, lucid::all_sections());
    app.add_option("--clock", config.plant_sim.clock, "shorthand for --plant_sim.clock")
        ->check(CLI::IsMember({"realtime", "lockstep"}));
    app.add_option("--duration", config.plant_sim.duration_s, "shorthand for --plant_sim.duration_s [s]")
        ->check(CLI::Range(0.0, 1e7));
    app.add_option("--seed", config.plant_sim.seed, "shorthand for --plant_sim.seed")->check(CLI::NonNegativeNumber);
    app.add_option("--summary", summary_path, "write the run's ground-truth metrics as JSON to this file");
    lucid::parse_command_line(app, argc, argv);
    // Shorthands were stored into config before the files were read: re-apply them on top.
    const auto clock = config.plant_sim.clock;
    const auto duration = config.plant_sim.duration_s;
    const auto seed = config.plant_sim.seed;
    cli_config.resolve();
    if (app.count("--clock")) config.plant_sim.clock = clock;
    if (app.count("--duration")) config.plant_sim.duration_s = duration;
    if (app.count("--seed")) config.plant_sim.seed = seed;
    lucid::validate(config);
    lucid::setup_logging("plant-sim", common.log_level);
    lucid::install_stop_signals();
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);  // 1 us timer slack: 5 kHz needs tight wake-ups

    lucid::Bus bus(common.lcm_url);
    const lucid::Channels channels{common.channel_prefix};
    PlantNode node(config, bus, channels);
    spdlog::info(
        "K = {} N/m, c = {} N*s/m, m_r = {} kg, m_h = {} kg, {} Hz, {} clock, {} s, seed {}; publishing {} and "
        "{} on {}",
        config.coupling.stiffness_n_per_m, config.coupling.damping_n_s_per_m, config.robot.mass_kg,
        config.human.mass_kg, config.loop.rate_hz, config.plant_sim.clock, config.plant_sim.duration_s,
        config.plant_sim.seed, channels.sensor(), channels.sim_truth(), bus.url());
    const int rc = node.run();
    const std::string summary = node.summary_json();
    spdlog::info("summary:\n{}", summary);
    if (!summary_path.empty()) lucid::write_text_file(summary_path, summary);  // IoError: exit 3
    return rc;
  });
}
