// SPDX-License-Identifier: MIT
#pragma once
// lucid-plant-sim as a node on a lucid::Bus: the simulated bench publishes sensor_sample_t
// (SENSOR) and sim_truth_t (SIM_TRUTH) every tick and applies actuator_cmd_t (COMMAND).
//   realtime: ticks at loop.rate_hz on the bus's clock (TickSchedule); the command answering
//             sample k acts from tick k+1 (one tick of transport delay, as on the bench).
//   lockstep: tick k+1 only after the command for sample k or a counted timeout (LockstepWait);
//             deterministic and as fast as the loop.
// Commands pass lucid::CommandGate exactly as the hardware bridge and the board apply them
// (docs/SAFETY.md). At the end, summary_json() holds the ground-truth metrics.

#include <cstdint>
#include <functional>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <lucid/sim_truth_t.hpp>
#include <string>
#include <vector>

#include "lucid/analysis/run_stats.hpp"
#include "lucid/common/bus.hpp"
#include "lucid/config/config.hpp"
#include "lucid/core/command_gate.hpp"
#include "lucid/core/lockstep.hpp"
#include "lucid/core/seq_tracker.hpp"
#include "lucid/plant_sim/simulation.hpp"

namespace lucid::plant_sim {

struct PlantMetrics {
  int64_t ticks = 0;
  analysis::RunStats f_i;  ///< true interaction force at or after plant_sim.metrics_start_s, N
  analysis::RunStats f_h;  ///< human force over the same ticks, N
  int64_t estimates_matched = 0;
  analysis::RunStats estimate_error;  ///< matched estimates at or after metrics_start_s, N
  int64_t commands_late = 0;          ///< realtime: the command for the previous sample had not arrived
  int64_t lockstep_timeouts = 0;      ///< lockstep: no command within the timeout
  int64_t retries = 0;                ///< lockstep: samples re-sent
  int64_t watchdog_zero_ticks = 0;    ///< ticks the drive applied zero force for want of a command
};

class PlantNode {
 public:
  /// A realtime wake-up this late re-anchors the schedule (a stall of the simulator itself), us.
  static constexpr int64_t kStallUs = 1000;

  /// `pil`: the plant of a processor-in-the-loop run: its samples go on PIL_SENSOR and its
  /// commands come from PIL_COMMAND (lucid-hw-bridge --pil passes them through the board), so
  /// SENSOR and COMMAND stay the board's, as on the bench.
  PlantNode(const SystemConfig& config, Bus& bus, const Channels& channels, bool pil = false);

  /// Runs the experiment until plant_sim.duration_s or `stop()`. Returns 1 when no command
  /// answered the first sample within plant_sim.startup_timeout_s, else 0.
  int run(const std::function<bool()>& stop);

  [[nodiscard]] std::string summary_json() const;
  [[nodiscard]] const PlantMetrics& metrics() const { return metrics_; }
  [[nodiscard]] const CommandGate& gate() const { return gate_; }
  [[nodiscard]] int64_t stream_id() const { return stream_id_; }

 private:
  static constexpr std::size_t kTruthRing = 1U << 16;

  void report(int64_t now_us);
  void on_command(const actuator_cmd_t& c);
  void on_estimate(const estimate_t& e);
  double command_for(int64_t seq);
  bool wait_for_command(int64_t seq, double timeout_s, double retry_s, const std::function<bool()>& stop);
  void publish_tick();

  SystemConfig config_;
  Bus& bus_;
  Channels channels_;
  std::string sensor_channel_;
  std::string command_channel_;
  Simulation sim_;
  std::vector<double> truth_f_i_;
  int64_t stream_id_;
  /// sample_utime's timeline: the monotonic clock, put on the wall clock's epoch once, at start,
  /// so that a step of the wall clock (NTP) does not move it (sensor_sample_t.sample_utime).
  int64_t timeline_offset_us_;
  CommandGate gate_;
  TickSchedule schedule_;
  bool drive_timeout_ = false;
  bool rejected_since_sample_ = false;
  int64_t last_report_us_ = 0;
  int64_t reported_rejected_ = 0;
  int8_t last_mode_ = -1;
  sensor_sample_t last_sample_{};
  sim_truth_t last_truth_{};
  SeqTracker commands_;
  SeqTracker estimates_;
  PlantMetrics metrics_;
};

}  // namespace lucid::plant_sim
