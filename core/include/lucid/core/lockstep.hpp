// SPDX-License-Identifier: MIT
#pragma once
// The lockstep protocol, sample side (the plant simulator today, the hardware bridge's
// host-loop mode next): after publishing sample k, wait until the command answering k has
// arrived, re-sending the sample every `retry_us` (a lost sample or command must not stall the
// run: the estimator and controller answer a repeat from their caches) and giving up after
// `timeout_us` (counted; the drive then applies what its command gate decides). Pure: the
// caller publishes and passes in the newest answered seq and the time. No heap, no clock of its own.

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace lucid {

class LockstepWait {
 public:
  enum class Action : uint8_t {
    kWait,      ///< keep handling traffic for up to wait_budget_us()
    kResend,    ///< publish the same sample again now, then keep waiting
    kAnswered,  ///< the command for the sample arrived
    kTimedOut,  ///< no command within the timeout: go on without it
  };

  LockstepWait(int64_t timeout_us, int64_t retry_us)
      : timeout_us_(std::max<int64_t>(0, timeout_us)), retry_us_(std::max<int64_t>(1, retry_us)) {}

  /// Sample `seq` was published at `now_us`.
  void start(int64_t seq, int64_t now_us) {
    seq_ = seq;
    start_us_ = now_us;
    next_resend_us_ = now_us + retry_us_;
    done_ = false;
  }

  /// `answered_seq`: the newest seq a command has answered (-1: none).
  [[nodiscard]] Action poll(int64_t answered_seq, int64_t now_us) {
    if (done_) return Action::kAnswered;
    if (answered_seq >= seq_) {
      done_ = true;
      return Action::kAnswered;
    }
    if (now_us - start_us_ >= timeout_us_) {
      done_ = true;
      ++timeouts_;
      return Action::kTimedOut;
    }
    if (now_us >= next_resend_us_) {
      next_resend_us_ = now_us + retry_us_;
      ++resends_;
      return Action::kResend;
    }
    return Action::kWait;
  }

  /// Microseconds until poll() has something to do without new traffic (a resend or the timeout).
  [[nodiscard]] int64_t wait_budget_us(int64_t now_us) const {
    return std::max<int64_t>(0, std::min(next_resend_us_, start_us_ + timeout_us_) - now_us);
  }

  [[nodiscard]] int64_t seq() const { return seq_; }
  [[nodiscard]] int64_t resends() const { return resends_; }
  [[nodiscard]] int64_t timeouts() const { return timeouts_; }

 private:
  int64_t timeout_us_;
  int64_t retry_us_;
  int64_t seq_ = -1;
  int64_t start_us_ = 0;
  int64_t next_resend_us_ = 0;
  bool done_ = true;
  int64_t resends_ = 0;
  int64_t timeouts_ = 0;
};

/// The wall-clock schedule of a real-time tick loop: tick k is due at anchor + (k - anchor_tick)
/// x period. A wake-up later than `stall_us` (the loop itself was not scheduled: a loaded host,
/// a VM) re-anchors the schedule there instead of bursting through the missed ticks.
class TickSchedule {
 public:
  TickSchedule(double rate_hz, int64_t start_us, int64_t stall_us)
      : period_us_(1e6 / rate_hz), anchor_us_(start_us), stall_us_(stall_us) {}

  [[nodiscard]] int64_t deadline_us(int64_t tick) const {
    return anchor_us_ + static_cast<int64_t>(std::llround(static_cast<double>(tick - anchor_tick_) * period_us_));
  }

  /// Tick `tick` starts at `now_us` (at or after its deadline).
  void started(int64_t tick, int64_t now_us) {
    const int64_t late_us = now_us - deadline_us(tick);
    if (static_cast<double>(late_us) > period_us_) ++overruns_;
    if (late_us > stall_us_) {
      ++stalls_;
      stalled_us_ += late_us;
      anchor_us_ = now_us;
      anchor_tick_ = tick;
    }
  }

  [[nodiscard]] int64_t overruns() const { return overruns_; }  ///< ticks started more than a period late
  [[nodiscard]] int64_t stalls() const { return stalls_; }      ///< re-anchored wake-ups
  [[nodiscard]] int64_t stalled_us() const { return stalled_us_; }

 private:
  double period_us_;
  int64_t anchor_us_;
  int64_t anchor_tick_ = 0;
  int64_t stall_us_;
  int64_t overruns_ = 0;
  int64_t stalls_ = 0;
  int64_t stalled_us_ = 0;
};

}  // namespace lucid
