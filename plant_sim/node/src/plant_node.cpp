// SPDX-License-Identifier: MIT
#include "lucid/plant_sim/node/plant_node.hpp"

#include <spdlog/spdlog.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "lucid/plant_sim/sample_message.hpp"
#include "lucid/plant_sim/sim_setup.hpp"

namespace lucid::plant_sim {

PlantNode::PlantNode(const SystemConfig& config, Bus& bus, const Channels& channels, bool pil)
    : config_(config),
      bus_(bus),
      channels_(channels),
      sensor_channel_(pil ? channels.pil_sensor() : channels.sensor()),
      command_channel_(pil ? channels.pil_command() : channels.command()),
      sim_(simulation_params(config)),
      truth_f_i_(kTruthRing, std::nan("")),
      stream_id_(new_random_id()),
      timeline_offset_us_(bus.wall_us() - bus.now_us()),
      gate_(stream_id_, std::max<int64_t>(1, std::llround(config.actuator.command_timeout_s * config.loop.rate_hz)),
            std::llround(config.loop.stream_timeout_s * config.loop.rate_hz), config.actuator.force_limit_n),
      schedule_(config.loop.rate_hz, bus.now_us(), kStallUs) {
  bus_.subscribe<actuator_cmd_t>(command_channel_, [this](const actuator_cmd_t& m) { on_command(m); });
  bus_.subscribe<estimate_t>(channels_.estimate(), [this](const estimate_t& m) { on_estimate(m); });
  spdlog::info(
      "K = {} N/m, c = {} N*s/m, m_r = {} kg, m_h = {} kg, {} Hz, {} clock, {} s, seed {}; publishing {} and {} on {}",
      config.coupling.stiffness_n_per_m, config.coupling.damping_n_s_per_m, config.robot.mass_kg, config.human.mass_kg,
      config.loop.rate_hz, config.plant_sim.clock, config.plant_sim.duration_s, config.plant_sim.seed, sensor_channel_,
      channels_.sim_truth(), bus_.url());
}

int PlantNode::run(const std::function<bool()>& stop) {
  const double rate = config_.loop.rate_hz;
  const int64_t total = config_.plant_sim.duration_s > 0 ? std::llround(config_.plant_sim.duration_s * rate) : -1;
  const bool lockstep = config_.plant_sim.clock == "lockstep";

  publish_tick();
  if (!wait_for_command(0, config_.plant_sim.startup_timeout_s, /*retry_s=*/0.05, stop)) {
    if (stop()) return 0;
    if (config_.plant_sim.startup_timeout_s > 0) {
      spdlog::error(
          "no command answered the first sample within {} s: are lucid-estimator and "
          "lucid-controller running on {} with channel prefix '{}'?",
          config_.plant_sim.startup_timeout_s, bus_.url(), channels_.prefix);
      return 1;
    }
  }
  spdlog::info("started ({} clock)", config_.plant_sim.clock);
  const int64_t start_us = bus_.now_us();
  schedule_ = TickSchedule(rate, start_us, kStallUs);
  sim_.advance(command_for(0));
  while (!stop() && (total < 0 || sim_.seq() < total)) {
    const int64_t k = sim_.seq();
    report(bus_.now_us());
    if (lockstep) {
      publish_tick();
      if (!wait_for_command(k, config_.plant_sim.lockstep_timeout_s, /*retry_s=*/0.02, stop)) {
        if (stop()) break;
        ++metrics_.lockstep_timeouts;
      }
      sim_.advance(command_for(k));
    } else {
      const int64_t deadline = schedule_.deadline_us(k);
      for (int64_t now = bus_.now_us(); now < deadline && !stop(); now = bus_.now_us()) {
        bus_.handle_for(deadline - now);
      }
      schedule_.started(k, bus_.now_us());
      bus_.handle_for(0);
      // The command in effect over [t_k, t_k+1] is the newest one that has arrived by t_k.
      if (gate_.latest_seq() < k - 1) ++metrics_.commands_late;
      const double f = command_for(k - 1);
      publish_tick();
      sim_.advance(f);
    }
  }
  // Let the last estimates arrive before the metrics are final.
  const int64_t drain_until = bus_.now_us() + 100000;
  for (int64_t now = bus_.now_us(); now < drain_until; now = bus_.now_us()) bus_.handle_for(drain_until - now);
  const double wall_s = static_cast<double>(bus_.now_us() - start_us) * 1e-6;
  spdlog::info("{} ticks ({:.3f} s simulated) in {:.3f} s wall clock", metrics_.ticks,
               static_cast<double>(metrics_.ticks) / rate, wall_s);
  return 0;
}

std::string PlantNode::summary_json() const {
  const auto& m = metrics_;
  nlohmann::ordered_json j;  // NaN and infinity are written as null
  j["clock"] = config_.plant_sim.clock;
  j["seed"] = config_.plant_sim.seed;
  j["controller_mode_seen"] = static_cast<int>(last_mode_);
  j["ticks"] = m.ticks;
  j["duration_s"] = static_cast<double>(m.ticks) / config_.loop.rate_hz;
  j["metrics_start_s"] = config_.plant_sim.metrics_start_s;
  j["rms_f_i_n"] = m.f_i.count() > 0 ? m.f_i.rms() : 0.0;
  j["max_abs_f_i_n"] = m.f_i.max_abs();
  j["rms_f_h_n"] = m.f_h.count() > 0 ? m.f_h.rms() : 0.0;
  j["estimates_matched"] = m.estimates_matched;
  j["estimates_missing"] = m.ticks - m.estimates_matched;
  j["estimate_rmse_n"] = m.estimate_error.rms();
  j["estimate_max_abs_error_n"] = m.estimate_error.max_abs();
  j["commands_received"] = commands_.received();
  j["command_seq_gaps"] = commands_.lost();
  j["commands_late"] = m.commands_late;
  j["lockstep_timeouts"] = m.lockstep_timeouts;
  j["lockstep_retries"] = m.retries;
  j["watchdog_zero_ticks"] = m.watchdog_zero_ticks;
  j["overruns"] = schedule_.overruns();
  j["stalls"] = schedule_.stalls();
  j["stalled_s"] = static_cast<double>(schedule_.stalled_us()) * 1e-6;
  j["stream_id"] = stream_id_;
  j["commands_rejected"] = gate_.rejected();
  nlohmann::ordered_json by_reason = nlohmann::ordered_json::object();
  for (int i = 0; i < CommandGate::kVerdicts; ++i) {
    const auto v = static_cast<CommandGate::Verdict>(i);
    if (v == CommandGate::Verdict::kAccepted || v == CommandGate::Verdict::kDuplicate) continue;
    by_reason[CommandGate::to_string(v)] = gate_.count(v);
  }
  j["commands_rejected_by_reason"] = by_reason;
  j["decode_errors"] = bus_.decode_errors();
  return j.dump(2) + "\n";
}

void PlantNode::report(int64_t now_us) {
  if (now_us - last_report_us_ < 1000000) return;
  last_report_us_ = now_us;
  bus_.report_errors(now_us);
  if (gate_.rejected() == reported_rejected_) return;
  std::string why;
  for (int i = 0; i < CommandGate::kVerdicts; ++i) {
    const auto v = static_cast<CommandGate::Verdict>(i);
    if (v == CommandGate::Verdict::kAccepted || v == CommandGate::Verdict::kDuplicate) continue;
    if (gate_.count(v) > 0)
      why += fmt::format("{}{} {}", why.empty() ? "" : ", ", gate_.count(v), CommandGate::to_string(v));
  }
  spdlog::warn("{} commands refused since the last report (in all: {}); the drive applied none of them",
               gate_.rejected() - reported_rejected_, why);
  reported_rejected_ = gate_.rejected();
}

void PlantNode::on_command(const actuator_cmd_t& c) {
  const auto v = gate_.offer(c.stream_id, c.source_id, c.seq, c.f_r);
  if (v != CommandGate::Verdict::kAccepted) {
    if (v != CommandGate::Verdict::kDuplicate) rejected_since_sample_ = true;
    return;
  }
  static_cast<void>(commands_.observe(c.seq));
  last_mode_ = c.mode;
}

void PlantNode::on_estimate(const estimate_t& e) {
  const auto r = estimates_.observe(e.seq);
  if (r == SeqTracker::Result::kDuplicate || r == SeqTracker::Result::kOutOfOrder) return;
  if (e.seq < 0 || e.seq >= sim_.seq() + 1 || sim_.seq() - e.seq >= static_cast<int64_t>(kTruthRing)) return;
  const double truth = truth_f_i_[static_cast<std::size_t>(e.seq) % kTruthRing];
  if (!std::isfinite(truth)) return;
  const double err = e.f_i - truth;
  ++metrics_.estimates_matched;
  if (static_cast<double>(e.seq) / config_.loop.rate_hz < config_.plant_sim.metrics_start_s) return;
  metrics_.estimate_error.add(err);
}

double PlantNode::command_for(int64_t seq) {
  const CommandGate::Applied a = gate_.force_for(seq);
  drive_timeout_ = a.timeout;
  if (a.timeout) ++metrics_.watchdog_zero_ticks;
  return a.f_r_n;
}

bool PlantNode::wait_for_command(int64_t seq, double timeout_s, double retry_s, const std::function<bool()>& stop) {
  LockstepWait wait(seconds_to_us(timeout_s), seconds_to_us(retry_s));
  wait.start(seq, bus_.now_us());
  while (!stop()) {
    const int64_t now = bus_.now_us();
    switch (wait.poll(gate_.latest_seq(), now)) {
      case LockstepWait::Action::kAnswered:
        return true;
      case LockstepWait::Action::kTimedOut:
        return false;
      case LockstepWait::Action::kResend:
        bus_.publish(sensor_channel_, last_sample_);
        bus_.publish(channels_.sim_truth(), last_truth_);
        ++metrics_.retries;
        break;
      case LockstepWait::Action::kWait:
        break;
    }
    bus_.handle_for(wait.wait_budget_us(now));
  }
  return gate_.latest_seq() >= seq;
}

void PlantNode::publish_tick() {
  const auto m = sim_.measure();
  const auto t = sim_.truth();
  const int64_t now = bus_.wall_us();
  const int64_t taken = bus_.now_us() + timeline_offset_us_;
  sensor_sample_t& s = last_sample_;
  s.utime = now;
  s.sample_utime = taken;
  s.seq = t.seq;
  s.stream_id = stream_id_;
  s.drive = (drive_timeout_ ? sensor_sample_t::DRIVE_TIMEOUT : 0) |
            (rejected_since_sample_ ? sensor_sample_t::DRIVE_REJECTED : 0) |
            (gate_.conflict_recent(t.seq) ? sensor_sample_t::DRIVE_CONFLICT : 0);
  rejected_since_sample_ = false;
  fill_sample(m, s);
  sim_truth_t& tr = last_truth_;
  tr.utime = now;
  tr.sample_utime = taken;
  tr.seq = t.seq;
  fill_truth(t, tr);
  tr.commands_late = metrics_.commands_late + metrics_.lockstep_timeouts;
  truth_f_i_[static_cast<std::size_t>(t.seq) % kTruthRing] = t.out.f_i;
  ++metrics_.ticks;
  if (t.t_s >= config_.plant_sim.metrics_start_s) {
    metrics_.f_i.add(t.out.f_i);
    metrics_.f_h.add(t.f_h);
  }
  gate_.published(t.seq);
  bus_.publish(sensor_channel_, s);
  bus_.publish(channels_.sim_truth(), tr);
}

}  // namespace lucid::plant_sim
