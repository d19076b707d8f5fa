// SPDX-License-Identifier: MIT
#include "lucid/hw_bridge/emu/board_emu.hpp"

#include <fcntl.h>
#include <pty.h>
#include <spdlog/spdlog.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "lucid/common/process.hpp"
#include "lucid/plant_sim/sample_message.hpp"
#include "lucid/plant_sim/sim_setup.hpp"

namespace lucid::hw_bridge {

namespace {

/// A TickSchedule wake-up this late re-anchors the schedule (a stall of the emulator), us.
constexpr int64_t kStallUs = 1000;

// Set by the handlers (any thread may take the signal), taken by the emulator's tick.
std::atomic<bool> g_fault_signals{false};  ///< install_fault_signals() was called
std::atomic<int> g_pull_cable{0};
std::atomic<int> g_reset_board{0};
double g_pull_for_s = 0.0;  ///< written before the handlers are installed
static_assert(std::atomic<int>::is_always_lock_free, "the signal handlers need lock-free atomics");

void on_fault_signal(int signal) {
  if (signal == SIGUSR1) g_pull_cable.store(1);
  if (signal == SIGUSR2) g_reset_board.store(1);
}

/// A tick already late still sleeps this long, us: an emulator slower than its 5 kHz (a debug or
/// sanitizer build, a slow machine) at SCHED_FIFO must not take its core from everything else.
constexpr int64_t kMinSleepUs = 20;

void sleep_until_us(int64_t deadline_us) {
  deadline_us = std::max(deadline_us, monotonic_us() + kMinSleepUs);
  // monotonic_us() is CLOCK_MONOTONIC in us: sleep on the same clock, absolute.
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_us / 1000000);
  ts.tv_nsec = static_cast<long>((deadline_us % 1000000) * 1000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace

BoardEmu::BoardEmu(const SystemConfig& config, Bus& bus, const Channels& channels, const EmuOptions& options)
    : config_(config),
      bus_(bus),
      channels_(channels),
      options_(options),
      sim_(plant_sim::simulation_params(config)),
      board_(std::in_place, identity()),  // identity() reads config_ and options_, initialised before
      schedule_(config.loop.rate_hz, monotonic_us(), kStallUs) {
  if (options_.link_path.empty()) throw std::runtime_error("lucid-board-emu needs a link path (--link)");
  plug();
}

BoardEmu::~BoardEmu() {
  if (master_ >= 0) ::close(master_);
  if (slave_ >= 0) ::close(slave_);
  if (!pty_name_.empty()) (void)::unlink(options_.link_path.c_str());
}

void BoardEmu::plug() {
  if (master_ >= 0) return;
  int master = -1, slave = -1;
  char name[256] = {};
  if (::openpty(&master, &slave, name, nullptr, nullptr) != 0) {
    throw std::runtime_error(std::string("openpty: ") + std::strerror(errno));
  }
  termios tio{};
  ::tcgetattr(slave, &tio);
  ::cfmakeraw(&tio);
  ::tcsetattr(slave, TCSANOW, &tio);
  ::fcntl(master, F_SETFL, ::fcntl(master, F_GETFL) | O_NONBLOCK);
  ::fcntl(master, F_SETFD, FD_CLOEXEC);
  ::fcntl(slave, F_SETFD, FD_CLOEXEC);
  // The link appears atomically: a bridge never opens a half-made one.
  const std::string tmp = options_.link_path + ".new";
  (void)::unlink(tmp.c_str());
  if (::symlink(name, tmp.c_str()) != 0 || ::rename(tmp.c_str(), options_.link_path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    ::close(master);
    ::close(slave);
    throw std::runtime_error("cannot make the link " + options_.link_path + " -> " + name + ": " + why);
  }
  master_ = master;
  slave_ = slave;  // held open: the line stays up while the bridge reconnects
  pty_name_ = name;
  spdlog::info("board on {} (link {})", pty_name_, options_.link_path);
}

void BoardEmu::unplug() {
  if (master_ < 0) return;
  ::close(master_);
  ::close(slave_);
  master_ = slave_ = -1;
  (void)::unlink(options_.link_path.c_str());
  ++unplugs_;
  spdlog::info("unplugged {} at t = {:.3f} s", pty_name_, sim_.time_s());
}

void BoardEmu::exchange(int64_t now_us) {
  if (master_ < 0) return;
  uint8_t buffer[4096];
  for (int i = 0; i < 16; ++i) {
    const ssize_t n = ::read(master_, buffer, sizeof buffer);
    if (n <= 0) break;
    board_->receive(buffer, static_cast<std::size_t>(n), static_cast<uint32_t>(now_us - start_us_));
  }
  board::Outbox& out = board_->outbox();
  while (out.size() > 0) {
    const ssize_t n = ::write(master_, out.data(), out.size());
    if (n <= 0) {
      ++write_blocked_;  // the bridge does not read: the outbox fills and counts its drops
      break;
    }
    out.consume(static_cast<std::size_t>(n));
  }
}

void BoardEmu::idle_tick(int64_t now_us) {
  exchange(now_us);
  (void)board_->tick(sensor_block(sim_.measure()), static_cast<uint32_t>(now_us - start_us_));
  exchange(now_us);
}

board::Identity BoardEmu::identity() const {
  // A stream id drawn at each boot, nonzero: a new one tells the host the board restarted.
  return board::Identity{options_.firmware_build, static_cast<uint32_t>(new_random_id()) | 1U,
                         static_cast<float>(config_.loop.rate_hz)};
}

void BoardEmu::BoardCounters::add(const link::StatusPayload& s) {
  faults |= s.faults;
  heartbeat_misses += s.heartbeat_misses;
  tx_dropped += s.tx_dropped;
  stale_frames += s.stale_frames;
  crc_errors += s.crc_errors;
  watchdog_zero_ticks += s.watchdog_zero_ticks;
  max_loop_us = std::max<int64_t>(max_loop_us, s.max_loop_us);
}

void BoardEmu::reset_board() {
  ticks_before_reset_ += board_->ticks();
  before_reset_.add(board_->status(0));
  board_.emplace(identity());
  ++resets_;
  spdlog::info("board reset at t = {:.3f} s (board tick {})", sim_.time_s(), ticks_before_reset_);
}

void BoardEmu::apply_faults(double t_s) {
  if (g_fault_signals) {  // lucid-board-emu: SIGUSR1, SIGUSR2 since the last tick
    if (g_pull_cable.exchange(0) != 0) pull_cable_for(g_pull_for_s);
    if (g_reset_board.exchange(0) != 0) reset_board_next_tick();
  }
  if (options_.unplug_at_s >= 0.0) {
    const bool out = t_s >= options_.unplug_at_s && t_s < options_.unplug_at_s + options_.unplug_for_s;
    if (out && plugged()) unplug();
    if (!out && !plugged() && plug_back_at_s_ < 0.0) plug();
  }
  if (pull_for_s_ >= 0.0) {
    unplug();
    plug_back_at_s_ = t_s + pull_for_s_;
    pull_for_s_ = -1.0;
  } else if (plug_back_at_s_ >= 0.0 && t_s >= plug_back_at_s_) {
    plug();
    plug_back_at_s_ = -1.0;
  }
  const bool reset_due = options_.reset_at_s >= 0.0 && !reset_at_done_ && t_s >= options_.reset_at_s;
  if (reset_due) reset_at_done_ = true;
  if (reset_pending_ || reset_due) {
    reset_pending_ = false;
    reset_board();
  }
}

void BoardEmu::tick(int64_t now_us) {
  const double t_s = sim_.time_s();
  apply_faults(t_s);
  exchange(now_us);
  const auto started = std::chrono::steady_clock::now();
  const plant_sim::Measured m = sim_.measure();
  const plant_sim::TickTruth truth = sim_.truth();
  const float f = board_->tick(sensor_block(m), static_cast<uint32_t>(now_us - start_us_));
  const auto took = std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - started);
  board_->loop_time(static_cast<uint32_t>(took.count()));
  sim_.advance(static_cast<double>(f));
  exchange(now_us);

  if (board_->configured()) {
    ++ticks_configured_;
  } else if (ticks_configured_ > 0) {
    ++ticks_unconfigured_after_config_;
  }
  last_mode_ = static_cast<int>(board_->mode());
  if (truth.t_s >= config_.plant_sim.metrics_start_s) {
    f_i_.add(truth.out.f_i);
    f_h_.add(truth.f_h);
    if (board_->configured()) estimate_error_.add(static_cast<double>(board_->last_estimate_n()) - truth.out.f_i);
  }
  sim_truth_t tr{};
  tr.utime = bus_.wall_us();
  tr.sample_utime = tr.utime;
  // The board's tick: SENSOR's seq (the board ticked while it waited for a host); after a board
  // reset the bench's count goes on, while the new board's SENSOR stream starts again at 0.
  tr.seq = board_ticks() - 1;
  plant_sim::fill_truth(truth, tr);
  tr.commands_late = 0;  // the board's command acts at its own sample
  bus_.publish(channels_.sim_truth(), tr);
}

void BoardEmu::run(const std::function<bool()>& stop) {
  const double rate = config_.loop.rate_hz;
  const int64_t total = config_.plant_sim.duration_s > 0 ? std::llround(config_.plant_sim.duration_s * rate) : -1;
  start_us_ = monotonic_us();
  schedule_ = TickSchedule(rate, start_us_, kStallUs);
  int64_t last_report = start_us_;
  // The board runs from power-on; the experiment (simulated time) starts once a host has
  // configured it, or after plant_sim.startup_timeout_s without one (then unconfigured: zero force).
  const int64_t wait_until = start_us_ + seconds_to_us(config_.plant_sim.startup_timeout_s);
  while (!stop() && !board_->configured() && monotonic_us() < wait_until) {
    const int64_t k = board_ticks();
    sleep_until_us(schedule_.deadline_us(k));
    const int64_t now = monotonic_us();
    schedule_.started(k, now);
    idle_tick(now);
  }
  if (!board_->configured() && !stop()) {
    spdlog::warn("no host configured the board within {} s: running unconfigured (zero force)",
                 config_.plant_sim.startup_timeout_s);
  }
  const int64_t first = board_ticks();
  spdlog::info("experiment starts at board tick {}", first);
  while (!stop() && (total < 0 || sim_.seq() < total)) {
    const int64_t k = board_ticks();
    sleep_until_us(schedule_.deadline_us(k));
    const int64_t now = monotonic_us();
    schedule_.started(k, now);
    tick(now);
    if (now - last_report > 1000000) {
      last_report = now;
      bus_.handle_for(0);
      bus_.report_errors(now);
    }
  }
  spdlog::info("{} ticks ({:.3f} s simulated) in {:.3f} s wall clock", sim_.seq(), sim_.time_s(),
               static_cast<double>(monotonic_us() - start_us_) * 1e-6);
}

std::string BoardEmu::summary_json() const {
  // Every board of the run: the ones before the last reset, and this one.
  BoardCounters s = before_reset_;
  s.add(board_->status(0));
  nlohmann::ordered_json j;  // NaN and infinity are written as null
  j["clock"] = "realtime";
  j["board"] = "emu";
  j["seed"] = config_.plant_sim.seed;
  j["controller_mode_seen"] = last_mode_;
  j["ticks"] = sim_.seq();
  j["duration_s"] = sim_.time_s();
  j["metrics_start_s"] = config_.plant_sim.metrics_start_s;
  j["rms_f_i_n"] = f_i_.count() > 0 ? f_i_.rms() : 0.0;
  j["max_abs_f_i_n"] = f_i_.max_abs();
  j["rms_f_h_n"] = f_h_.count() > 0 ? f_h_.rms() : 0.0;
  // The board estimates and commands at every tick it holds a configuration: what is missing
  // is the ticks without one after the first CONFIG (there should be none).
  j["estimates_matched"] = ticks_configured_;
  j["estimates_missing"] = ticks_unconfigured_after_config_;
  j["estimate_rmse_n"] = estimate_error_.rms();
  j["estimate_max_abs_error_n"] = estimate_error_.max_abs();
  j["command_seq_gaps"] = ticks_unconfigured_after_config_;
  j["commands_late"] = 0;
  j["lockstep_timeouts"] = 0;
  j["watchdog_zero_ticks"] = s.watchdog_zero_ticks;
  j["overruns"] = schedule_.overruns();
  j["stalls"] = schedule_.stalls();
  j["stalled_s"] = static_cast<double>(schedule_.stalled_us()) * 1e-6;
  j["board_faults"] = s.faults;
  j["board_heartbeat_misses"] = s.heartbeat_misses;
  j["board_tx_dropped"] = s.tx_dropped;
  j["board_stale_frames"] = s.stale_frames;
  j["board_max_loop_us"] = s.max_loop_us;
  j["board_crc_errors"] = s.crc_errors;
  j["unplugs"] = unplugs_;
  j["board_resets"] = resets_;
  j["pty_write_blocked"] = write_blocked_;
  j["decode_errors"] = bus_.decode_errors();
  return j.dump(2) + "\n";
}

void install_fault_signals(double pull_for_s) {
  g_pull_for_s = pull_for_s;
  g_fault_signals = true;
  install_signal_handler(SIGUSR1, on_fault_signal, true);  // a pty read or write it lands in resumes
  install_signal_handler(SIGUSR2, on_fault_signal, true);
}

}  // namespace lucid::hw_bridge
