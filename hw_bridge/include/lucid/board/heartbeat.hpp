// SPDX-License-Identifier: MIT
#pragma once
// The board's watchdog on the host (issue 13, docs/SAFETY.md): a host that stops sending
// HEARTBEAT for board.heartbeat_timeout_s may have crashed, hung or lost the cable; the board
// then faults its supervisor (Supervisor::host_lost), which ramps the force to zero within the
// fault ramp. Time is the board's tick count. Portable: no heap, no exceptions, no clock.

#include <cstdint>

namespace lucid::board {

class HeartbeatWatchdog {
 public:
  /// `timeout_ticks` >= 1: the ticks a heartbeat keeps the host alive.
  explicit HeartbeatWatchdog(int64_t timeout_ticks) : timeout_ticks_(timeout_ticks < 1 ? 1 : timeout_ticks) {}

  /// A valid HEARTBEAT of the live session arrived at `tick`.
  void heard(int64_t tick) {
    last_ = tick;
    heard_ = true;
    expired_ = false;
  }

  /// The host counts as alive at `tick`: a heartbeat within the last timeout_ticks.
  [[nodiscard]] bool alive(int64_t tick) const { return heard_ && tick - last_ < timeout_ticks_; }

  /// True on the one tick the host stops counting as alive (once per silence); never before a
  /// first heartbeat (the board does not arm without one).
  [[nodiscard]] bool expired(int64_t tick) {
    if (!heard_ || expired_ || alive(tick)) return false;
    expired_ = true;
    ++misses_;
    return true;
  }

  /// A new timeout (a new CONFIG); whether the host is heard, and the misses, are kept.
  void retime(int64_t timeout_ticks) { timeout_ticks_ = timeout_ticks < 1 ? 1 : timeout_ticks; }

  /// Silences since boot (STATUS heartbeat_misses).
  [[nodiscard]] uint32_t misses() const { return misses_; }
  [[nodiscard]] int64_t timeout_ticks() const { return timeout_ticks_; }

 private:
  int64_t timeout_ticks_;
  int64_t last_ = 0;
  bool heard_ = false;
  bool expired_ = false;
  uint32_t misses_ = 0;
};

}  // namespace lucid::board
