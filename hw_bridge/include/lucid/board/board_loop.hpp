// SPDX-License-Identifier: MIT
#pragma once
// The interface board's loop: what the STM32 runs at 5 kHz, and what lucid-board-emu runs on
// the host around a simulated plant. One tick per sensor sample:
//
//   tick(sensor, now_us) -> the force to apply over the next period
//     board loop: the estimator (CONFIG's estimator_model: the bench filter, or the
//                 attachment-agnostic one with the MODEL's calibration), the supervisor and
//                 the control law decide it;
//     host loop:  the newest HOST_COMMAND that passes the command gate (CommandGate: this
//                 board's stream, a tick already sent, not older than the command timeout),
//                 while the board's own supervisor is running; zero otherwise.
//     Either way: no heartbeat within board.heartbeat_timeout_s faults the supervisor and the
//     force ramps to zero within the fault ramp; a non-finite input gives zero at once; the
//     result is clamped to the force limit; a non-finite result gives zero.
//   receive(bytes) -> host frames, each answered in the outbox (ACK or NACK with a reason)
//     HEARTBEAT  opens or keeps the link session (its session id); the first of a session
//                is answered with STATUS (the handshake: version, build, config fingerprint).
//     CONFIG     only while DISABLED at zero force; validated (config_check.hpp); on a NACK
//                the configuration in force is kept.
//     MODEL      the same rules; held for the next CONFIG with estimator_model = agnostic
//                and this MODEL's CRC in model_crc (otherwise that CONFIG is NACKed kNoModel).
//                STATUS's fingerprint covers the CONFIG and the MODEL in force
//                (link::config_fingerprint).
//     REQUEST    only from the live session (its session id, heartbeat alive), rate limited
//                (a disarm never: it only lowers the force).
//     HOST_COMMAND only in host-loop mode, from the live session.
//     PIL_SENSOR only on a processor-in-the-loop board (Identity::pil), from the live session:
//                held as the next tick's sample (take_pil_sample); one not taken before the next
//                arrives is superseded and counted. Such a board sends TELEMETRY every tick (each
//                answers its sample: pil_tick), whatever the decimation.
//   Every frame of the host carries a seq that must grow within a link session: a repeated or
//   older one is dropped and counted (STATUS stale_frames), never acted on.
// Outgoing frames (TELEMETRY every telemetry_decimation ticks, STATUS at status_rate_hz, the
// answers) go to the outbox; the driver drains it into the UART. A full outbox drops the frame
// and counts it (STATUS tx_dropped): the loop never waits for the link.
// Portable: no heap, no exceptions, no I/O, no clock (time comes in as arguments).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>

#include "lucid/board/board_setup.hpp"
#include "lucid/board/config_check.hpp"
#include "lucid/board/heartbeat.hpp"
#include "lucid/controller/supervisor.hpp"
#include "lucid/core/command_gate.hpp"
#include "lucid/core/rate_limiter.hpp"
#include "lucid/core/sensor_bits.hpp"
#include "lucid/estimator/bench_estimator.hpp"
#include "lucid/link/frames.hpp"

namespace lucid::board {

namespace board_flag = link::telemetry_flag;

/// The board's transmit buffer: whole frames, drained by the driver as the link takes them.
class Outbox {
 public:
  static constexpr std::size_t kCapacity = 4096;

  /// Room kept for STATUS and ACKs: TELEMETRY never takes the last of it, so a link loaded
  /// beyond its budget loses telemetry, never the answers.
  static constexpr std::size_t kControlReserve = 4 * link::kMaxWireSize;

  /// Encodes a frame; false (and counted) when it does not fit (for `bulk` frames: when it would
  /// eat into the control reserve).
  template <class P>
  bool push(const P& payload, uint32_t seq, bool bulk = false) {
    const std::size_t need = link::kMaxWireSize + (bulk ? kControlReserve : 0U);
    const std::size_t n =
        kCapacity - size_ >= need ? link::encode_frame(payload, seq, buffer_ + size_, kCapacity - size_) : 0;
    if (n == 0) {
      ++dropped_;
      return false;
    }
    size_ += n;
    return true;
  }
  [[nodiscard]] const uint8_t* data() const { return buffer_; }
  [[nodiscard]] std::size_t size() const { return size_; }
  /// The driver sent the first `n` bytes.
  void consume(std::size_t n) {
    n = std::min(n, size_);
    std::memmove(buffer_, buffer_ + n, size_ - n);
    size_ -= n;
  }
  [[nodiscard]] uint32_t dropped() const { return dropped_; }

 private:
  uint8_t buffer_[kCapacity]{};
  std::size_t size_ = 0;
  uint32_t dropped_ = 0;
};

/// Who this board is (STATUS, TELEMETRY).
struct Identity {
  uint32_t firmware_build = 0;
  uint32_t stream_id = 0;     ///< drawn at boot, nonzero: a new one tells the host the board restarted
  float loop_rate_hz = 5000;  ///< the rate this board really ticks at: a CONFIG saying another is refused
  bool pil = false;           ///< processor in the loop: the sensors arrive as PIL_SENSOR frames
};

template <typename Scalar>
class BoardLoop {
 public:
  /// Before any CONFIG: TELEMETRY every this many ticks (a slow link must not overflow).
  static constexpr uint32_t kUnconfiguredDecimation = 50;
  /// Before any CONFIG: STATUS this often, us.
  static constexpr uint32_t kUnconfiguredStatusUs = 100000;
  /// REQUEST and CONFIG frames the board takes: sustained per second, and at once.
  static constexpr double kRequestRateHz = 50.0;
  static constexpr double kRequestBurst = 20.0;

  explicit BoardLoop(const Identity& id) : id_(id) {}

  // ---- what the tests and the driver read ----
  [[nodiscard]] bool configured() const { return holder_.valid(); }
  [[nodiscard]] const link::ConfigPayload& config() const { return holder_.config(); }
  [[nodiscard]] controller::Mode mode() const { return sup_ ? sup_->mode() : controller::Mode::kDisabled; }
  [[nodiscard]] uint32_t faults() const { return sup_ ? sup_->faults() : 0U; }
  [[nodiscard]] uint32_t session() const { return session_; }
  [[nodiscard]] bool host_alive() const { return watchdog_.alive(tick_); }
  [[nodiscard]] int64_t ticks() const { return tick_; }
  /// The force the last tick returned, N.
  [[nodiscard]] Scalar applied_n() const { return applied_n_; }
  /// The board's estimate of f_i at the last tick, N (0 before a CONFIG).
  [[nodiscard]] Scalar last_estimate_n() const { return est_out_.f_i; }
  [[nodiscard]] uint32_t stale_frames() const { return stale_frames_; }
  [[nodiscard]] Outbox& outbox() { return outbox_; }
  [[nodiscard]] const link::DecodeCounters& decode_counters() const { return decoder_.counters(); }
  /// Host loop: HOST_COMMANDs the command gate judged `v` (0 before a CONFIG).
  [[nodiscard]] int64_t commands(CommandGate::Verdict v) const { return gate_ ? gate_->count(v) : 0; }

  /// The compute time of the tick just done, us (the driver measures it): TELEMETRY carries it,
  /// STATUS its maximum, and a tick longer than the period is an overrun.
  void loop_time(uint32_t us) {
    loop_time_us_ = static_cast<uint16_t>(std::min<uint32_t>(us, 0xFFFFU));
    max_loop_us_ = std::max(max_loop_us_, loop_time_us_);
    if (us > period_us_) ++overruns_;
  }

  /// Bytes from the host, in order (any amount, from a UART ring or a read()).
  void receive(const uint8_t* data, std::size_t n, uint32_t now_us) {
    while (n > 0) {
      std::size_t taken = 0;
      const link::DecodeStatus status = decoder_.push(data, n, taken);
      data += taken;
      n -= taken;
      if (status == link::DecodeStatus::kFrame) handle_frame(now_us);
    }
  }

  /// Like receive(), but stops after the frame that makes a PIL sample pending: the bytes it
  /// consumed (all `n` when no sample became pending). Lockstep processor in the loop: every
  /// frame before sample k is handled before tick k, every frame after it after tick k, so the
  /// loop's result is a function of the byte stream alone, not of when the bytes arrived.
  std::size_t receive_until_sample(const uint8_t* data, std::size_t n, uint32_t now_us) {
    std::size_t used = 0;
    while (used < n) {
      std::size_t taken = 0;
      const link::DecodeStatus status = decoder_.push(data + used, n - used, taken);
      used += taken;
      if (status != link::DecodeStatus::kFrame) continue;
      const bool was_pending = pil_pending_;
      handle_frame(now_us);
      if (pil_pending_ && !was_pending) return used;
    }
    return n;
  }

  /// The PIL sample that arrived since the last call, if any (false: none).
  bool take_pil_sample(link::PilSensorPayload& out) {
    if (!pil_pending_) return false;
    out = pil_sample_;
    pil_pending_ = false;
    have_pil_taken_ = true;
    pil_taken_ = out.tick;
    return true;
  }
  [[nodiscard]] bool pil_pending() const { return pil_pending_; }

  /// HEARTBEATs of the live session taken since boot: the driver's sign that the host lives
  /// while the loop does not tick (a lockstep wait).
  [[nodiscard]] uint32_t heartbeats() const { return heartbeats_; }
  /// The heartbeat timeout in force, us (before a CONFIG: the default).
  [[nodiscard]] uint32_t heartbeat_timeout_us() const {
    return static_cast<uint32_t>(static_cast<int64_t>(watchdog_.timeout_ticks()) * period_us_);
  }

  /// The host fell silent while the loop was not ticking (a lockstep wait for a sample): the
  /// supervisor faults now, as the heartbeat watchdog would have, and ramps to zero from here.
  void host_silent() {
    ++pil_host_silent_;
    on_host_silent();
  }

  /// No tick this period (a lockstep wait): STATUS still goes out when one is owed (the
  /// handshake, a mode change, a new fingerprint) or `periodic` (the driver's own clock says so).
  void idle(uint32_t now_us, bool periodic) {
    if (status_now_ || periodic) send_status(now_us);
  }

  /// The tick on a PIL sample: TELEMETRY says which one (pil_tick).
  [[nodiscard]] Scalar tick_pil(const link::PilSensorPayload& p, uint32_t now_us) {
    pil_tick_ = p.tick;
    return tick(p.sensor, now_us);
  }

  /// A free-running cycle counter the loop reads around its own parts of a tick (estimator,
  /// control, frames); nullptr (the default): those parts are not timed.
  using CycleCounter = uint32_t (*)();
  void set_cycle_counter(CycleCounter counter) { counter_ = counter; }
  /// The driver's parts of the step under way (receive, transmit), in cycles: counted with the
  /// step's loop_cycles().
  void part_cycles(link::TickPart part, uint32_t cycles) { step_parts_[part] += cycles; }

  /// The whole cost of one timer period (every step in it): over `cycles_per_period` is an overrun.
  void period_cycles(uint32_t cycles, uint32_t cycles_per_period) {
    if (cycles > cycles_per_period) ++overruns_;
  }

  /// The cost of the step just done in CPU cycles (STATUS tick_cycles_*; source: 1 DWT, 2
  /// SysTick). `tick`: false for a period without a tick (a lockstep wait), which counts for
  /// CONFIGs only.
  void loop_cycles(uint32_t cycles, uint32_t cycles_per_period, uint8_t source, bool tick = true) {
    (void)cycles_per_period;  // overruns are a period's (period_cycles), not a step's
    cycle_source_ = source;
    uint32_t parts[link::kTickParts];
    std::memcpy(parts, step_parts_, sizeof parts);
    std::memset(step_parts_, 0, sizeof step_parts_);
    if (configs_ != configs_counted_) {  // discretising a new model: disabled at zero force, counted apart
      configs_counted_ = configs_;
      config_cycles_max_ = std::max(config_cycles_max_, cycles);
      return;
    }
    if (!tick) return;
    for (int p = 0; p < link::kTickParts; ++p) part_sum_[p] += parts[p];
    cycles_last_ = cycles;
    cycles_max_ = std::max(cycles_max_, cycles);
    cycles_sum_ += cycles;
    ++cycles_count_;
  }

  /// One loop tick with the sensors sampled at `now_us` (board clock): the force to apply.
  [[nodiscard]] Scalar tick(const link::SensorBlock& sensor, uint32_t now_us) {
    const int64_t k = tick_;
    now_us_ = now_us;
    if (watchdog_.expired(k)) on_host_silent();
    link::TelemetryPayload t{};
    t.stream_id = id_.stream_id;
    t.sample_time_us = now_us;
    t.sensor = sensor;
    t.loop_time_us = loop_time_us_;
    t.pil_tick = pil_tick_;
    Scalar f = Scalar(0);
    if (!configured()) {
      t.estimate_status = static_cast<uint16_t>(estimate_status::kNotInitialised);
      t.mode = static_cast<uint8_t>(controller::Mode::kDisabled);
    } else {
      f = configured_tick(sensor, t);
    }
    if (!std::isfinite(f)) f = Scalar(0);
    if (configured()) {
      const auto limit = static_cast<Scalar>(holder_.config().force_limit_n);
      f = std::clamp(f, -limit, limit);
    }
    applied_n_ = f;
    t.f_cmd = static_cast<float>(f);
    const uint32_t decimation = id_.pil        ? 1U
                                : configured() ? holder_.config().telemetry_decimation
                                               : kUnconfiguredDecimation;
    const uint32_t framing = stamp();
    if (telemetry_due(k, decimation)) (void)outbox_.push(t, static_cast<uint32_t>(k), /*bulk=*/true);
    if (status_due(now_us)) send_status(now_us);
    step_parts_[link::kPartFrames] += stamp() - framing;
    if (configured()) step_parts_[link::kPartControl] += framing - control_start_;
    ++tick_;
    return f;
  }

  /// The STATUS the board would send now.
  [[nodiscard]] link::StatusPayload status(uint32_t now_us) const {
    link::StatusPayload s{};
    s.pil = id_.pil ? 1 : 0;
    s.tick_cycles_last = cycles_last_;
    s.tick_cycles_max = cycles_max_;
    s.tick_cycles_mean = cycles_count_ > 0 ? static_cast<uint32_t>(cycles_sum_ / cycles_count_) : 0U;
    s.cycle_source = cycle_source_;
    for (int p = 0; p < link::kTickParts; ++p) {
      const uint64_t mean = cycles_count_ > 0 ? part_sum_[p] / cycles_count_ : 0U;
      s.part_cycles_mean[p] = static_cast<uint16_t>(std::min<uint64_t>(mean, 0xFFFFU));
    }
    s.config_cycles_max = config_cycles_max_;
    s.pil_superseded = pil_superseded_;
    s.pil_host_silent = pil_host_silent_;
    s.loop_mode = configured() ? holder_.config().loop_mode : 0;
    s.mode = static_cast<uint8_t>(mode());
    s.firmware_build = id_.firmware_build;
    s.config_fingerprint = configured() ? fingerprint_ : 0U;
    s.uptime_ms = now_us / 1000U;
    const link::DecodeCounters& d = decoder_.counters();
    s.frames_rx = d.frames;
    s.crc_errors = d.crc_errors;
    s.cobs_errors = d.cobs_errors;
    s.length_errors = d.length_errors + d.version_errors + d.overflows;
    s.overruns = overruns_;
    s.max_loop_us = max_loop_us_;
    s.heartbeat_misses = watchdog_.misses();
    s.heartbeat_echo_us = heartbeat_echo_us_;
    s.heartbeat_age_us = heartbeat_echo_us_ != 0U ? now_us - heartbeat_rx_us_ : 0U;
    s.stream_id = id_.stream_id;
    s.session = session_;
    if (sup_) {
      s.owner = static_cast<uint32_t>(sup_->owner_session());
      s.faults = static_cast<uint16_t>(sup_->faults());
      s.degraded = sup_->degraded() ? 1 : 0;
      s.f_des = static_cast<float>(sup_->force_target_n());
      const auto& g = sup_->gains();
      s.robot_mass_kg = static_cast<float>(g.robot_mass_kg);
      s.kp_acc_kg = static_cast<float>(g.kp_acc_kg);
      s.ki_acc_n_s_per_m = static_cast<float>(g.ki_acc_n_s_per_m);
      s.kp_force = static_cast<float>(g.kp_force);
      s.kd_force_s = static_cast<float>(g.kd_force_s);
    }
    s.transition_reason = static_cast<uint8_t>(last_reason_);
    s.stale_frames = stale_frames_;
    s.requests_dropped = requests_dropped_;
    s.commands_rejected = gate_ ? static_cast<uint32_t>(gate_->rejected()) : 0U;
    s.tx_dropped = outbox_.dropped();
    s.watchdog_zero_ticks = command_zero_ticks_;
    return s;
  }

 private:
  using Estimator = estimator::bench::Estimator<Scalar>;

  [[nodiscard]] Scalar configured_tick(const link::SensorBlock& sensor, link::TelemetryPayload& t) {
    namespace ctl = controller;
    const link::ConfigPayload& c = holder_.config();
    const estimator::bench::Sample<Scalar> s{
        Scalar(sensor.x_r),  Scalar(sensor.xd_r),  Scalar(sensor.xdd_r), Scalar(sensor.f_r), Scalar(sensor.x_h),
        Scalar(sensor.xd_h), Scalar(sensor.xdd_h), Scalar(sensor.f_i),   sensor.valid,       sensor.fresh};
    const uint32_t estimating = stamp();
    if (bench_) {
      bench_->step(s, est_out_);
    } else {
      agnostic_step(s);
    }
    control_start_ = stamp();
    step_parts_[link::kPartEstimator] += control_start_ - estimating;
    const auto& e = est_out_;
    t.f_i = static_cast<float>(e.f_i);
    t.fd_i = static_cast<float>(e.fd_i);
    t.var_f_i = static_cast<float>(e.var_f_i);
    t.xd_r = static_cast<float>(e.xd_r);
    t.xdd_r = static_cast<float>(e.xdd_r);
    t.xd_h = static_cast<float>(e.xd_h);
    t.xdd_h = static_cast<float>(e.xdd_h);
    t.estimate_status = static_cast<uint16_t>(e.status);

    ctl::TickInput<Scalar> in{};
    in.estimate = ctl::estimate_health(e.status, 0, 0);
    if (in.estimate == ctl::EstimateHealth::kOk && !plausible_estimate(c))
      in.estimate = ctl::EstimateHealth::kImplausible;
    last_f_i_ = e.f_i;
    have_f_i_ = in.estimate == ctl::EstimateHealth::kOk;
    in.sensor_inputs = {s.xdd_h, s.xdd_r, s.xd_h, s.xd_r, Scalar(0), Scalar(0), Scalar(0), Scalar(0)};
    constexpr uint32_t kSignals = sensor_bit::kXddH | sensor_bit::kXddR | sensor_bit::kXdH | sensor_bit::kXdR;
    in.sensor_signals_fitted = (sensor.valid & kSignals) == kSignals;
    in.estimate_inputs =
        sup_->config().estimate_signals
            ? ctl::Inputs<Scalar>{e.xdd_h, e.xdd_r, e.xd_h, e.xd_r, e.f_i, e.fd_i, Scalar(0), Scalar(0)}
            : ctl::Inputs<Scalar>{s.xdd_h, s.xdd_r, s.xd_h, s.xd_r, e.f_i, e.fd_i, Scalar(0), Scalar(0)};
    in.sample_age_s = Scalar(0);
    in.seq_gap = 0;
    in.sample_plausible = plausible_sensor(sensor, c);
    const ctl::TickOutput<Scalar> out = sup_->step(in);
    if (out.transition != ctl::Reason::kNone) {
      last_reason_ = out.transition;
      status_now_ = true;  // the host hears of every mode change at once
    }
    last_out_ = out;
    t.mode = static_cast<uint8_t>(out.mode);
    t.flags = static_cast<uint8_t>(out.command.flags & board_flag::kControllerFlags);
    t.fault_bits = static_cast<uint16_t>(sup_->faults());
    if (static_cast<LoopMode>(c.loop_mode) == LoopMode::kBoard) return out.command.f_r;

    // Host loop: the host's command, while the board's own supervisor runs; its fault ramp.
    gate_->published(tick_);
    const CommandGate::Applied a = gate_->force_for(tick_ - 1);
    const bool entering_fault = out.mode == ctl::Mode::kFault && !host_in_fault_;
    host_in_fault_ = out.mode == ctl::Mode::kFault;
    if (out.mode == ctl::Mode::kFault) {
      if (entering_fault) {
        host_fault_from_n_ = applied_n_;
        host_fault_ticks_ = 0;
      }
      // A NaN or a conflict, now or during the ramp: zero at once.
      if ((sup_->faults() & (ctl::fault::kNanInput | ctl::fault::kStreamConflict)) != 0U)
        host_fault_from_n_ = Scalar(0);
      host_fault_ticks_ = std::min(host_fault_ticks_ + 1, fault_ramp_ticks_);
      t.flags |= board_flag::kCommandTimeout;  // the host's law must restart from zero
      return host_fault_from_n_ * Scalar(fault_ramp_ticks_ - host_fault_ticks_) / Scalar(fault_ramp_ticks_);
    }
    if (!ctl::is_running(out.mode) || a.timeout) {
      // Zero that is not the host's own command: say so (SENSOR's DRIVE_TIMEOUT), so the host's
      // supervisor fades its terms in from zero instead of stepping to its current command.
      if (ctl::is_running(out.mode)) ++command_zero_ticks_;
      t.flags |= board_flag::kCommandTimeout;
      return Scalar(0);
    }
    return static_cast<Scalar>(a.f_r_n);
  }

  /// The agnostic estimator on the sample (as the host's AgnosticAdapter feeds it: a signal not
  /// valid and fresh is NaN, a missing f_r 0), its output in the bench filter's form: the
  /// human's motion and the robot's acceleration are not estimated (NaN).
  void agnostic_step(const estimator::bench::Sample<Scalar>& s) {
    const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
    const auto usable = [&](uint32_t bit, Scalar v) { return (s.valid & s.fresh & bit) != 0U ? v : nan; };
    const estimator::agnostic::Sample<Scalar> in{
        usable(sensor_bit::kXr, s.x_r),     usable(sensor_bit::kXdR, s.xd_r),
        usable(sensor_bit::kXddR, s.xdd_r), (s.valid & sensor_bit::kFr) != 0U ? s.f_r : Scalar(0),
        usable(sensor_bit::kXh, s.x_h),     usable(sensor_bit::kXdH, s.xd_h),
        usable(sensor_bit::kXddH, s.xdd_h)};
    estimator::agnostic::Output<Scalar> o{};
    agnostic_->step(in, o);
    auto& e = est_out_;
    e.f_i = o.f_i;
    e.fd_i = o.fd_i;
    e.f_h = nan;
    e.var_f_i = o.var_f_i;
    e.xd_r = o.state(estimator::agnostic::kXdR);
    e.xdd_r = nan;
    e.xd_h = nan;
    e.xdd_h = nan;
    e.nis = o.nis;
    e.nis_dof = o.nis_dof;
    e.status = (o.rejected ? estimate_status::kRejectedSample : 0U) | (o.gated ? estimate_status::kGatedOutlier : 0U) |
               (agnostic_->initialised() ? 0U : estimate_status::kNotInitialised);
  }

  [[nodiscard]] bool plausible_estimate(const link::ConfigPayload& c) const {
    const auto& e = est_out_;
    const auto within = [](Scalar v, float bound) { return std::isfinite(v) && std::fabs(v) <= Scalar(bound); };
    const bool step_ok = !have_f_i_ || std::fabs(e.f_i - last_f_i_) <= Scalar(c.max_estimate_step_n);
    const bool common = within(e.f_i, c.max_estimate_n) && within(e.fd_i, c.max_estimate_rate_n_per_s) &&
                        std::isfinite(e.var_f_i) && e.var_f_i >= Scalar(0) && within(e.xd_r, c.max_speed_m_per_s) &&
                        step_ok;
    if (!bench_) return common;  // the agnostic model estimates no human motion and no acceleration
    return common && within(e.xd_h, c.max_speed_m_per_s) && within(e.xdd_r, c.max_acceleration_m_per_s2) &&
           within(e.xdd_h, c.max_acceleration_m_per_s2);
  }

  [[nodiscard]] static bool plausible_sensor(const link::SensorBlock& s, const link::ConfigPayload& c) {
    const auto ok = [](float v, float bound) { return !std::isfinite(v) || std::fabs(v) <= bound; };
    return ok(s.xd_r, c.max_speed_m_per_s) && ok(s.xd_h, c.max_speed_m_per_s) &&
           ok(s.xdd_r, c.max_acceleration_m_per_s2) && ok(s.xdd_h, c.max_acceleration_m_per_s2);
  }

  /// The supervisor is armed, running or still fading out: the host must be heard.
  [[nodiscard]] bool engaged() const {
    return sup_ && (sup_->mode() != controller::Mode::kDisabled || last_out_.ramping || applied_n_ != Scalar(0));
  }

  void on_host_silent() {
    if (!sup_) return;
    const controller::Reason r = sup_->host_lost();
    if (r != controller::Reason::kNone) {
      last_reason_ = r;
      status_now_ = true;
    } else if (sup_->mode() == controller::Mode::kDisabled) {
      // Not engaged: nothing to stop, but an autostart must not arm without a host.
      controller::SupervisorConfig<Scalar> sc = sup_->config();
      sc.autostart = controller::Mode::kDisabled;
      sup_.emplace(sc);
    }
  }

  /// k % decimation == 0, without a 64-bit division per tick (a library call of ~100
  /// instructions on the Cortex-M4): the phase is counted, and computed afresh only when the
  /// decimation changes or a tick was skipped.
  [[nodiscard]] bool telemetry_due(int64_t k, uint32_t decimation) {
    if (decimation <= 1U) return true;
    if (decimation != phase_decimation_ || k != phase_tick_) {
      phase_ = static_cast<uint32_t>(k % decimation);
      phase_decimation_ = decimation;
    }
    const bool due = phase_ == 0U;
    phase_ = phase_ + 1U == decimation ? 0U : phase_ + 1U;
    phase_tick_ = k + 1;
    return due;
  }

  [[nodiscard]] bool status_due(uint32_t now_us) const {
    return status_now_ || static_cast<uint32_t>(now_us - last_status_us_) >= status_period_us_;
  }

  [[nodiscard]] uint32_t stamp() const { return counter_ != nullptr ? counter_() : 0U; }

  void send_status(uint32_t now_us) {
    status_now_ = false;
    last_status_us_ = now_us;
    (void)outbox_.push(status(now_us), status_seq_++);
  }

  void answer(uint8_t type, uint32_t seq, link::AckReason reason, int32_t detail = 0) {
    link::AckPayload a{};
    a.acked_type = type;
    a.acked_seq = seq;
    a.reason = static_cast<uint8_t>(reason);
    a.detail = detail;
    (void)outbox_.push(a, ack_seq_++);
  }

  /// A frame of the live session must come after the last one (seq grows, wrapping at 2^32).
  [[nodiscard]] bool fresh_seq(uint32_t seq) {
    if (have_rx_seq_ && static_cast<int32_t>(seq - last_rx_seq_) <= 0) {
      ++stale_frames_;
      return false;
    }
    have_rx_seq_ = true;
    last_rx_seq_ = seq;
    return true;
  }

  void handle_frame(uint32_t now_us) {
    const link::FrameHeader& h = decoder_.header();
    const auto type = static_cast<link::FrameType>(h.type);
    switch (type) {
      case link::FrameType::kHeartbeat:
        on_heartbeat(h, now_us);
        return;
      case link::FrameType::kConfig:
      case link::FrameType::kModel:
      case link::FrameType::kRequest:
      case link::FrameType::kHostCommand:
      case link::FrameType::kPilSensor:
        break;
      default:
        answer(h.type, h.seq, link::AckReason::kUnknownType, h.type);
        return;
    }
    // Everything else belongs to the live session: heard recently, seq after the last one.
    if (session_ == 0U || !watchdog_.alive(tick_)) {
      answer(h.type, h.seq, link::AckReason::kWrongSession);
      return;
    }
    if (!fresh_seq(h.seq)) return;
    if (type == link::FrameType::kHostCommand) {
      on_host_command(h);
      return;
    }
    if (type == link::FrameType::kPilSensor) {
      on_pil_sensor(h);
      return;
    }
    // A disarm only lowers the force: a flood of other frames must never starve it.
    link::RequestPayload request{};
    const bool decoded = type == link::FrameType::kRequest && link::decode_payload(decoder_, request);
    const bool disarm = decoded && request.action == static_cast<uint8_t>(link::RequestAction::kDisarm);
    if (!disarm && !limiter_.allow(static_cast<int64_t>(now_us))) {
      ++requests_dropped_;
      answer(h.type, h.seq, link::AckReason::kRateLimited);
      return;
    }
    if (type == link::FrameType::kConfig) {
      on_config(h);
    } else if (type == link::FrameType::kModel) {
      on_model(h);
    } else if (!decoded) {
      answer(h.type, h.seq, link::AckReason::kBadPayload);
    } else {
      on_request(h, request);
    }
  }

  void on_heartbeat(const link::FrameHeader& h, uint32_t now_us) {
    link::HeartbeatPayload p{};
    if (!link::decode_payload(decoder_, p) || p.session == 0U) {
      answer(h.type, h.seq, link::AckReason::kBadPayload);
      return;
    }
    if (p.session != session_) {
      // Another host (a restarted bridge): whatever the old one was doing ends here.
      if (engaged()) on_host_lost_to_new_session();
      session_ = p.session;
      have_rx_seq_ = false;
      status_now_ = true;  // the handshake: the new host learns who this is at once
    }
    if (!fresh_seq(h.seq)) return;
    ++heartbeats_;
    watchdog_.heard(tick_);
    heartbeat_echo_us_ = p.host_time_us;
    heartbeat_rx_us_ = now_us;
  }

  void on_pil_sensor(const link::FrameHeader& h) {
    if (!id_.pil) {
      answer(h.type, h.seq, link::AckReason::kWrongMode);  // a board with its own sensors
      return;
    }
    link::PilSensorPayload p{};
    if (!link::decode_payload(decoder_, p)) {
      answer(h.type, h.seq, link::AckReason::kBadPayload);
      return;
    }
    // A sample not after the last one taken (a lockstep resend the host could not know arrived)
    // is dropped: the board computes on each sample once.
    if (have_pil_taken_ && static_cast<int32_t>(p.tick - pil_taken_) <= 0) {
      ++pil_superseded_;
      return;
    }
    if (pil_pending_) ++pil_superseded_;
    pil_sample_ = p;
    pil_pending_ = true;  // no ACK per sample: the tick's TELEMETRY answers it
  }

  void on_host_lost_to_new_session() {
    if (!sup_) return;
    const controller::Reason r = sup_->host_lost();
    if (r != controller::Reason::kNone) last_reason_ = r;
  }

  /// CONFIG and MODEL only while DISABLED at zero force and not in FAULT: otherwise NACKed
  /// kWrongState (true), so a reconfiguration never clears a fault or changes a running filter.
  bool refused_unless_idle(const link::FrameHeader& h) {
    if (!engaged() && !(sup_ && sup_->mode() == controller::Mode::kFault)) return false;
    answer(h.type, h.seq, link::AckReason::kWrongState, static_cast<int32_t>(mode()));
    return true;
  }

  void on_config(const link::FrameHeader& h) {
    link::ConfigPayload c{};
    if (!link::decode_payload(decoder_, c)) {
      answer(h.type, h.seq, link::AckReason::kBadPayload);
      return;
    }
    if (refused_unless_idle(h)) return;
    if (c.loop_rate_hz != id_.loop_rate_hz) {  // every timeout below is counted in this board's ticks
      answer(h.type, h.seq, link::AckReason::kOutOfRange, kLoopRateField);
      return;
    }
    // The agnostic model runs on the MODEL this CONFIG names, never on an older one held.
    if (c.estimator_model == static_cast<uint8_t>(link::EstimatorModel::kAgnostic) &&
        (!have_model_ || c.model_crc != model_crc_)) {
      answer(h.type, h.seq, link::AckReason::kNoModel, kModelCrcField);
      return;
    }
    const link::AckPayload ack = holder_.offer(c, h.seq);
    if (ack.reason == static_cast<uint8_t>(link::AckReason::kOk)) apply_config();
    (void)outbox_.push(ack, ack_seq_++);
    status_now_ = true;  // the new fingerprint
  }

  /// A MODEL: held for the next CONFIG that names it (the one in force is untouched).
  void on_model(const link::FrameHeader& h) {
    link::ModelPayload m{};
    if (!link::decode_payload(decoder_, m)) {
      answer(h.type, h.seq, link::AckReason::kBadPayload);
      return;
    }
    if (refused_unless_idle(h)) return;
    const link::AckPayload ack = check_model(m, h.seq);
    if (ack.reason == static_cast<uint8_t>(link::AckReason::kOk)) {
      model_ = m;
      model_crc_ = link::payload_crc(m);
      have_model_ = true;
    }
    (void)outbox_.push(ack, ack_seq_++);
  }

  void apply_config() {
    ++configs_;
    const link::ConfigPayload& c = holder_.config();
    const bool agnostic = c.estimator_model == static_cast<uint8_t>(link::EstimatorModel::kAgnostic);
    model_in_force_ = agnostic ? model_ : link::ModelPayload{};
    fingerprint_ = link::config_fingerprint(c, model_in_force_);
    if (agnostic) {
      bench_.reset();
      agnostic_.emplace(agnostic_estimator_config<Scalar>(c, model_in_force_));
    } else {
      agnostic_.reset();
      bench_.emplace(estimator_config<Scalar>(c));
    }
    sup_.emplace(supervisor_config<Scalar>(c));
    last_out_ = controller::TickOutput<Scalar>{};
    watchdog_.retime(ticks_of(c, c.heartbeat_timeout_s));
    status_period_us_ = static_cast<uint32_t>(1e6 / static_cast<double>(c.status_rate_hz));
    const int64_t timeout = ticks_of(c, c.command_timeout_s);
    gate_.emplace(static_cast<int64_t>(id_.stream_id), timeout, 4 * timeout, static_cast<double>(c.force_limit_n));
    fault_ramp_ticks_ = ticks_of(c, c.fault_ramp_s);
    have_f_i_ = false;
    host_in_fault_ = false;
  }

  void on_request(const link::FrameHeader& h, const link::RequestPayload& p) {
    namespace ctl = controller;
    if (p.session != session_) {
      answer(h.type, h.seq, link::AckReason::kWrongSession);
      return;
    }
    if (!configured()) {
      answer(h.type, h.seq, link::AckReason::kNoConfig);
      return;
    }
    if (p.action < static_cast<uint8_t>(link::RequestAction::kArm) ||
        p.action > static_cast<uint8_t>(link::RequestAction::kSetForceTarget)) {
      answer(h.type, h.seq, link::AckReason::kOutOfRange, 0);
      return;
    }
    ctl::RequestIn<Scalar> r{};
    r.kind = static_cast<ctl::RequestKind>(p.action);
    r.session = static_cast<int64_t>(p.client_session);
    r.mode = static_cast<ctl::Mode>(p.mode);
    r.f_des_n = static_cast<Scalar>(p.f_des);
    r.gains = {Scalar(p.robot_mass_kg), Scalar(p.kp_acc_kg), Scalar(p.ki_acc_n_s_per_m), Scalar(p.kp_force),
               Scalar(p.kd_force_s)};
    if (r.kind == ctl::RequestKind::kSetGains) {
      // The new gains pass the CONFIG's own checks: their ranges and the stability check.
      link::ConfigPayload candidate = holder_.config();
      candidate.robot_mass_kg = p.robot_mass_kg;
      candidate.kp_acc_kg = p.kp_acc_kg;
      candidate.ki_acc_n_s_per_m = p.ki_acc_n_s_per_m;
      candidate.kp_force = p.kp_force;
      candidate.kd_force_s = p.kd_force_s;
      const link::AckPayload verdict = check_config(candidate, h.seq);
      if (verdict.reason != static_cast<uint8_t>(link::AckReason::kOk) &&
          verdict.reason != static_cast<uint8_t>(link::AckReason::kUnstable)) {
        answer(h.type, h.seq, static_cast<link::AckReason>(verdict.reason), verdict.detail);
        return;
      }
      r.stable_modes = stable_modes(candidate);
    }
    const ctl::RequestOut out = sup_->request(r);
    if (out.accepted) {
      status_now_ = true;
      answer(h.type, h.seq, link::AckReason::kOk);
    } else {
      answer(h.type, h.seq, link::AckReason::kRefused, static_cast<int32_t>(out.refusal));
    }
  }

  void on_host_command(const link::FrameHeader& h) {
    link::HostCommandPayload p{};
    if (!link::decode_payload(decoder_, p)) {
      answer(h.type, h.seq, link::AckReason::kBadPayload);
      return;
    }
    if (!configured() || static_cast<LoopMode>(holder_.config().loop_mode) != LoopMode::kHost) {
      answer(h.type, h.seq, link::AckReason::kWrongMode);
      return;
    }
    if (p.session != session_) {
      answer(h.type, h.seq, link::AckReason::kWrongSession);
      return;
    }
    // The gate answers for itself (counted, in STATUS): no ACK per command at 5 kHz.
    (void)gate_->offer(static_cast<int64_t>(id_.stream_id), static_cast<int64_t>(session_), tick_seq(p.tick),
                       static_cast<double>(p.f_cmd));
  }

  /// The board tick a HOST_COMMAND's 32-bit tick names: the one nearest to now with those bits
  /// (so a tick not sent yet stays in the future, where the gate refuses it).
  [[nodiscard]] int64_t tick_seq(uint32_t tick32) const {
    const auto delta = static_cast<int32_t>(tick32 - static_cast<uint32_t>(tick_));
    return tick_ + delta;
  }

  Identity id_;
  link::FrameDecoder decoder_{/*join_mid_stream=*/true};  // the host may be sending before the board boots
  Outbox outbox_;
  ConfigHolder holder_;
  uint32_t fingerprint_ = 0;
  std::optional<Estimator> bench_;  ///< one of the two estimators, as CONFIG's estimator_model says
  std::optional<estimator::agnostic::Estimator<Scalar>> agnostic_;
  link::ModelPayload model_{};  ///< the last MODEL acknowledged
  uint32_t model_crc_ = 0;
  bool have_model_ = false;
  link::ModelPayload model_in_force_{};  ///< the MODEL the agnostic estimator in force was built from
  estimator::bench::Output<Scalar> est_out_{};
  std::optional<controller::Supervisor<Scalar>> sup_;
  controller::TickOutput<Scalar> last_out_{};
  std::optional<CommandGate> gate_;
  HeartbeatWatchdog watchdog_{100};
  RateLimiter limiter_{kRequestRateHz, kRequestBurst};
  int64_t tick_ = 0;
  uint32_t now_us_ = 0;
  uint32_t session_ = 0;
  bool have_rx_seq_ = false;
  uint32_t last_rx_seq_ = 0;
  uint64_t heartbeat_echo_us_ = 0;
  uint32_t heartbeat_rx_us_ = 0;
  Scalar applied_n_ = Scalar(0);
  Scalar last_f_i_ = Scalar(0);
  bool have_f_i_ = false;
  Scalar host_fault_from_n_ = Scalar(0);
  int64_t host_fault_ticks_ = 0;
  bool host_in_fault_ = false;
  int64_t fault_ramp_ticks_ = 1;
  controller::Reason last_reason_ = controller::Reason::kNone;
  bool status_now_ = false;
  uint32_t last_status_us_ = 0;
  uint32_t status_period_us_ = kUnconfiguredStatusUs;
  uint32_t status_seq_ = 0;
  uint32_t phase_ = 0;             ///< telemetry_due: phase_tick_ % phase_decimation_
  uint32_t phase_decimation_ = 0;  ///< 0: no phase counted yet
  int64_t phase_tick_ = -1;
  uint32_t ack_seq_ = 0;
  uint32_t period_us_ = static_cast<uint32_t>(1e6F / id_.loop_rate_hz);
  uint16_t loop_time_us_ = 0;
  uint16_t max_loop_us_ = 0;
  uint32_t overruns_ = 0;
  uint32_t stale_frames_ = 0;
  uint32_t requests_dropped_ = 0;
  uint32_t command_zero_ticks_ = 0;
  uint32_t heartbeats_ = 0;
  link::PilSensorPayload pil_sample_{};
  bool pil_pending_ = false;
  bool have_pil_taken_ = false;
  uint32_t pil_taken_ = 0;
  uint32_t pil_tick_ = 0;
  uint32_t pil_superseded_ = 0;
  uint32_t pil_host_silent_ = 0;
  uint32_t cycles_last_ = 0;
  uint32_t cycles_max_ = 0;
  uint64_t cycles_sum_ = 0;
  uint32_t cycles_count_ = 0;
  uint8_t cycle_source_ = 0;
  uint32_t configs_ = 0;
  uint32_t configs_counted_ = 0;
  uint32_t config_cycles_max_ = 0;
  CycleCounter counter_ = nullptr;
  uint32_t control_start_ = 0;
  uint32_t step_parts_[link::kTickParts] = {};  ///< the step under way
  uint64_t part_sum_[link::kTickParts] = {};    ///< over the ticks in cycles_count_
};

}  // namespace lucid::board
