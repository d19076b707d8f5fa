// SPDX-License-Identifier: MIT
#pragma once
// What the board's 5 kHz timer interrupt runs: link bytes in, the inputs, the board loop
// (BoardLoop: estimator, supervisor, control law, safety layer, codec), the actuator, link bytes
// out. The firmware calls on_timer() from its timer interrupt; the host's replay of a PIL run
// (lucid-fw-pil-replay) calls the same code, which is how a PIL run is checked bit for bit.
//
// The Io seam (firmware/src/pil_io.hpp, firmware/src/bench_io.hpp):
//   bool read(BoardLoop<float>& loop, link::PilSensorPayload& out)
//        this tick's sample (tick: the PIL sample's number, 0 for the bench's own sensors);
//        false: no new one (processor in the loop: none arrived this period)
//   void actuate(float f_n)   the force for the coming period
//   void transmit()           bytes wait in the transmit ring: start sending (the TX interrupt)
//   uint32_t cycles()         a free-running CPU cycle count (0 where there is none)
//   uint8_t cycle_source()    what cycles() counts (StatusPayload::cycle_source)
//
// Two clocks:
//   kFree      a tick every period on the newest sample; a period without one ticks on the
//              held sample marked not fresh (the estimator predicts). The bench, and PIL in
//              real time.
//   kLockstep  processor in the loop (the host's samples are the clock, in lockstep or in real
//              time): tick k waits for sample k, and every frame
//              before it in the byte stream is handled before tick k, every frame after it
//              after (BoardLoop::receive_until_sample). Board time is the sample's
//              (tick x period), so the result depends on the byte stream alone (frames between
//              samples are handled at that time plus the real time waited: only a stream that
//              hits the request limiter depends on timing). While waiting,
//              STATUS still goes out (BoardLoop::idle). If neither a sample nor a heartbeat of a
//              host that was there
//              arrives for the heartbeat timeout (board clock), the host is gone: the supervisor
//              faults at once (BoardLoop::host_silent) and the loop ticks free on the held
//              sample, so the force ramps to zero within the timeout plus the fault ramp.
// At most kMaxRxPerTick bytes are decoded per period: a flood of garbage costs bounded time,
// the rest waits in the ring (whose overflow is counted), and the loop keeps its period.
// Portable: no heap, no exceptions, no I/O of its own.

#include <cstddef>
#include <cstdint>

#include "lucid/board/board_loop.hpp"
#include "lucid/board/byte_ring.hpp"

namespace lucid::board {

enum class Clocking : uint8_t { kFree = 0, kLockstep = 1 };

template <class Io, std::size_t RxCapacity, std::size_t TxCapacity>
class BoardRunner {
 public:
  /// Link bytes decoded per period at most.
  static constexpr std::size_t kMaxRxPerTick = 512;
  /// A lockstep wait sends STATUS this often (board clock), so the host sees a live link, us.
  static constexpr uint32_t kIdleStatusUs = 100000;
  /// Lockstep: samples ticked per period at most (a host running ahead is caught up this fast).
  static constexpr int kMaxTicksPerPeriod = 4;

  struct Result {
    bool ticked = false;  ///< false: a lockstep period spent waiting for the sample
    float f_n = 0.0F;     ///< the force in effect
  };

  /// `cycles_per_period`: the CPU's budget per period (33 600 at 168 MHz and 5 kHz); a tick
  /// costing more is an overrun.
  BoardRunner(BoardLoop<float>& loop, Io& io, ByteRing<RxCapacity>& rx, ByteRing<TxCapacity>& tx, uint32_t period_us,
              uint32_t cycles_per_period, Clocking clocking)
      : loop_(loop),
        io_(io),
        rx_(rx),
        tx_(tx),
        period_us_(period_us),
        cycles_per_period_(cycles_per_period),
        clocking_(clocking) {}

  /// One timer period at `real_us` (the board's own clock). Lockstep: every sample that has
  /// arrived (up to kMaxTicksPerPeriod: the host's clock leads, the board follows it).
  Result on_timer(uint32_t real_us) {
    Result r{false, applied_n_};
    const uint32_t period_start = io_.cycles();
    uint32_t start = period_start;
    std::size_t rx_budget = kMaxRxPerTick;  // per period, whatever the steps in it
    for (int i = 0; i < kMaxTicksPerPeriod; ++i) {
      const Step step = step_once(real_us, rx_budget);
      const uint32_t end = io_.cycles();
      loop_.loop_cycles(end - start, cycles_per_period_, io_.cycle_source(), step != Step::kWaited);
      start = end;
      if (step == Step::kWaited) break;
      r.ticked = true;
      if (step != Step::kTickedOnSample || clocking_ != Clocking::kLockstep) break;
    }
    loop_.period_cycles(io_.cycles() - period_start, cycles_per_period_);
    r.f_n = applied_n_;
    return r;
  }

  [[nodiscard]] Clocking clocking() const { return clocking_; }
  [[nodiscard]] float applied_n() const { return applied_n_; }

 private:
  /// A host that was there has said nothing for the heartbeat timeout. Before any host there is
  /// nothing to stop (no CONFIG, no arming without one): the board waits without ticking.
  enum class Step : uint8_t { kWaited, kTickedOnSample, kTickedHeld };

  Step step_once(uint32_t real_us, std::size_t& rx_budget) {
    const bool lockstep = clocking_ == Clocking::kLockstep;
    // Frames are handled at board time: lockstep, the last sample's plus the real time waited
    // since (a board waiting for its first sample must still see time pass, or the request
    // limiter, which refills with time, would refuse every CONFIG once its burst is spent).
    const uint32_t waited_us = static_cast<uint32_t>(real_us - last_tick_real_us_);
    const uint32_t receiving = io_.cycles();
    drain_rx(lockstep ? board_us_ + waited_us : real_us, lockstep, rx_budget);
    if (loop_.heartbeats() != heartbeats_seen_) {
      heartbeats_seen_ = loop_.heartbeats();
      heard_real_us_ = real_us;
      silence_reported_ = false;
    }
    link::PilSensorPayload p{};
    const bool fresh = io_.read(loop_, p);
    loop_.part_cycles(link::kPartReceive, io_.cycles() - receiving);
    if (fresh) {
      held_ = p;
      heard_real_us_ = real_us;  // a sample is a sign of life too
    } else {
      if (lockstep && !silent(real_us)) {
        const bool periodic = static_cast<uint32_t>(real_us - idle_status_us_) >= kIdleStatusUs;
        if (periodic) idle_status_us_ = real_us;
        loop_.idle(board_us_, periodic);
        flush_tx();
        return Step::kWaited;
      }
      if (lockstep && !silence_reported_) {
        silence_reported_ = true;
        loop_.host_silent();
      }
      p = held_;
      p.sensor.fresh = 0;  // held: the estimator predicts
    }
    // Lockstep board time is the sample's; on a held sample it runs on by the real time waited,
    // so TELEMETRY's sample_time_us shows when the board gave up on the host.
    board_us_ = !lockstep ? real_us
                : fresh   ? p.tick * period_us_
                          : board_us_ + (waited_us > period_us_ ? waited_us : period_us_);
    last_tick_real_us_ = real_us;
    applied_n_ = loop_.tick_pil(p, board_us_);
    io_.actuate(applied_n_);
    const uint32_t transmitting = io_.cycles();
    flush_tx();
    loop_.part_cycles(link::kPartTransmit, io_.cycles() - transmitting);
    return fresh ? Step::kTickedOnSample : Step::kTickedHeld;
  }

  [[nodiscard]] bool silent(uint32_t real_us) const {
    return loop_.heartbeats() > 0 && static_cast<uint32_t>(real_us - heard_real_us_) > loop_.heartbeat_timeout_us();
  }

  void drain_rx(uint32_t now_us, bool lockstep, std::size_t& budget) {
    while (budget > 0 && !(lockstep && loop_.pil_pending())) {
      const uint8_t* bytes = nullptr;
      std::size_t n = rx_.peek(bytes);
      if (n == 0) return;
      if (n > budget) n = budget;
      const std::size_t used = lockstep ? loop_.receive_until_sample(bytes, n, now_us) : receive_all(bytes, n, now_us);
      rx_.consume(used);
      budget -= used;
    }
  }

  std::size_t receive_all(const uint8_t* bytes, std::size_t n, uint32_t now_us) {
    loop_.receive(bytes, n, now_us);
    return n;
  }

  void flush_tx() {
    Outbox& out = loop_.outbox();
    if (out.size() > 0) out.consume(tx_.push(out.data(), out.size()));
    if (!tx_.empty()) io_.transmit();
  }

  BoardLoop<float>& loop_;
  Io& io_;
  ByteRing<RxCapacity>& rx_;
  ByteRing<TxCapacity>& tx_;
  uint32_t period_us_;
  uint32_t cycles_per_period_;
  Clocking clocking_;
  link::PilSensorPayload held_{};
  uint32_t board_us_ = 0;
  uint32_t heard_real_us_ = 0;
  uint32_t heartbeats_seen_ = 0;
  bool silence_reported_ = false;
  uint32_t idle_status_us_ = 0;
  uint32_t last_tick_real_us_ = 0;
  float applied_n_ = 0.0F;
};

}  // namespace lucid::board
