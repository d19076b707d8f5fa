// SPDX-License-Identifier: MIT
#pragma once
// lucid-board-emu: the interface board without hardware. The board's own loop (BoardLoop: the
// codec, the bench estimator, the supervisor and control law, the safety layer - the code the
// firmware runs) in float around the simulated bench (plant_sim::Simulation), behind a
// pseudo-terminal that lucid-hw-bridge opens like a USB serial device. The pty's name is
// published as a symlink (like udev's /dev/serial/by-id links); unplug() removes both, plug()
// makes a new pair, so the bridge's reconnect runs as it would on a real cable.
//
// Real time at loop.rate_hz (TickSchedule: a stall of the emulator itself pauses simulated
// time). The board ticks from the start; simulated time starts once a host has configured it
// (as lucid-plant-sim waits for its first command), so runs with one seed are comparable. The command computed for
// sample k acts from sample k, as on the board. SIM_TRUTH is published on the bus for lucid metrics and plots;
// summary_json() has the ground-truth metrics the demo prints (the keys of lucid-plant-sim's summary).

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "lucid/analysis/run_stats.hpp"
#include "lucid/board/board_loop.hpp"
#include "lucid/common/bus.hpp"
#include "lucid/config/config.hpp"
#include "lucid/core/lockstep.hpp"
#include "lucid/plant_sim/simulation.hpp"

namespace lucid::hw_bridge {

/// A simulated reading as the board's sensor block (float, as the board samples).
[[nodiscard]] inline link::SensorBlock sensor_block(const plant_sim::Measured& m) {
  link::SensorBlock s{};
  s.x_r = static_cast<float>(m.x_r);
  s.xd_r = static_cast<float>(m.xd_r);
  s.xdd_r = static_cast<float>(m.xdd_r);
  s.f_r = static_cast<float>(m.f_r);
  s.x_h = static_cast<float>(m.x_h);
  s.xd_h = static_cast<float>(m.xd_h);
  s.xdd_h = static_cast<float>(m.xdd_h);
  s.f_i = static_cast<float>(m.f_i);
  s.valid = static_cast<uint16_t>(m.valid);
  s.fresh = static_cast<uint16_t>(m.fresh);
  return s;
}

struct EmuOptions {
  std::string link_path;                  ///< the symlink to the pty the bridge opens
  uint32_t firmware_build = 0x1E0C0001U;  ///< what STATUS reports
  double unplug_at_s = -1.0;              ///< simulated time of a cable pull (< 0: never)
  double unplug_for_s = 0.0;              ///< ... and how long it lasts
  double reset_at_s = -1.0;               ///< simulated time of a board reset (< 0: never)
};

class BoardEmu {
 public:
  /// Throws std::runtime_error when no pty can be made or the link cannot be written.
  BoardEmu(const SystemConfig& config, Bus& bus, const Channels& channels, const EmuOptions& options);
  ~BoardEmu();
  BoardEmu(const BoardEmu&) = delete;
  BoardEmu& operator=(const BoardEmu&) = delete;

  void plug();
  void unplug();
  /// Pulls the cable at the next tick for `seconds` (then puts it back), like unplug_at_s.
  void pull_cable_for(double seconds) { pull_for_s_ = seconds; }
  /// Resets the board at the next tick, as a watchdog reset or a brown-out would: a new board
  /// loop (a new stream id, no CONFIG: zero force at once) while the bench goes on and the pty
  /// stays open (a USB serial adapter outlives the MCU's reset).
  void reset_board_next_tick() { reset_pending_ = true; }
  [[nodiscard]] bool plugged() const { return master_ >= 0; }
  [[nodiscard]] const std::string& pty_name() const { return pty_name_; }

  /// Runs until plant_sim.duration_s of simulated time or `stop()`.
  void run(const std::function<bool()>& stop);
  /// One tick at `now_us` (monotonic): link in, sample, board tick, plant step, link out.
  void tick(int64_t now_us);
  /// A board tick before the experiment: the plant stands still (no SIM_TRUTH).
  void idle_tick(int64_t now_us);

  [[nodiscard]] std::string summary_json() const;
  [[nodiscard]] const board::BoardLoop<float>& board() const { return *board_; }
  [[nodiscard]] int64_t ticks() const { return sim_.seq(); }
  [[nodiscard]] int64_t board_resets() const { return resets_; }

 private:
  void exchange(int64_t now_us);
  /// Cable pulls and resets due at this tick (simulated time `t_s`).
  void apply_faults(double t_s);
  void reset_board();
  [[nodiscard]] board::Identity identity() const;
  /// Board ticks since start, across resets (the board's own count restarts at a reset).
  [[nodiscard]] int64_t board_ticks() const { return ticks_before_reset_ + board_->ticks(); }

  SystemConfig config_;
  Bus& bus_;
  Channels channels_;
  EmuOptions options_;
  plant_sim::Simulation sim_;
  std::optional<board::BoardLoop<float>> board_;  ///< always holds one; emplaced anew at a reset
  TickSchedule schedule_;
  int64_t start_us_ = 0;
  int master_ = -1;
  int slave_ = -1;
  std::string pty_name_;
  int64_t unplugs_ = 0;
  double pull_for_s_ = -1.0;      ///< a pull_cable_for() not yet applied (< 0: none)
  double plug_back_at_s_ = -1.0;  ///< simulated time to put a pulled cable back (< 0: none)
  bool reset_pending_ = false;
  bool reset_at_done_ = false;  ///< the reset of options_.reset_at_s happened
  int64_t resets_ = 0;
  int64_t ticks_before_reset_ = 0;  ///< board ticks of the boards before the last reset
  /// The counters of the boards before the last reset: the summary covers the whole run.
  struct BoardCounters {
    int64_t faults = 0;  ///< fault bits, ORed
    int64_t heartbeat_misses = 0, tx_dropped = 0, stale_frames = 0, crc_errors = 0, watchdog_zero_ticks = 0;
    int64_t max_loop_us = 0;  ///< the largest
    void add(const link::StatusPayload& s);
  };
  BoardCounters before_reset_;
  int64_t write_blocked_ = 0;
  int last_mode_ = -1;
  int64_t ticks_configured_ = 0;
  int64_t ticks_unconfigured_after_config_ = 0;
  analysis::RunStats f_i_;
  analysis::RunStats f_h_;
  analysis::RunStats estimate_error_;
};

/// Faults on request, for scripts/bench faults: SIGUSR1 pulls the cable for `pull_for_s`,
/// SIGUSR2 resets the board, each at the emulator's next tick. The handlers only set flags,
/// which are the process's: every emulator in the process takes them (lucid-board-emu has one).
void install_fault_signals(double pull_for_s);

}  // namespace lucid::hw_bridge
