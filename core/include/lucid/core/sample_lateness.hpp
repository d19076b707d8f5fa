// SPDX-License-Identifier: MIT
#pragma once
// How late a sample of the followed stream arrived (docs/SAFETY.md, "The sample stream"), with
// no clock shared between producer and consumer and no wall clock on the consumer:
//
//   d = arrival (the consumer's monotonic clock) - sample_utime (the producer's timeline)
//
// is the transport delay plus an unknown offset between the two clocks. The offset is what a
// wall-clock age cannot cope with: two hosts' clocks are never equal, an NTP step moves one by
// seconds, and a board's crystal drifts from the host's by tens of ppm (a fixed offset taken at
// the start is a millisecond off within a minute). Here the floor of d over a sliding window of
// the consumer's own time stands in for the offset plus the smallest delay, and
//
//   lateness = d - floor >= 0
//
// is how much later than the stream's best recent sample this one came: a stalled consumer
// working through its backlog, a sample held in a queue. When a whole block of arrival time
// passed with no sample (always so for a silence of 0.2 s or more), the floor from before counts
// for one more window, and the lower of it and any floor still held, so a backlog read after a
// stall, or after stall upon stall, is late by all it waited.
//
// The window is kBlocks blocks of `block_us` of arrival time (default 10 x 0.1 s): drift between
// the clocks shows as at most drift x window (100 ppm: 0.1 ms), a step of the consumer's wall
// clock not at all (the monotonic clock does not step), a step of the producer's timeline is
// forgotten after one window, and so is a forged sample's timestamp.
//
// What it cannot see: a transport delay constant from the start (no measurement on one clock
// can), and a delay that rises by less than the limit per window (at 1 ms, a backlog growing
// by under 1 ms a second); a step rise is late for one window, then the new normal. The drive
// bounds those on its own clock: its command watchdog and gate refuse a command more than
// actuator.command_timeout_s (10 ticks) after the sample it answers, which zeroes the force.
// Allocation-free, no I/O, no clock of its own (time is passed in): usable on the hot path and
// on the MCU.

#include <cstdint>
#include <limits>

namespace lucid {

class SampleLateness {
 public:
  static constexpr int kBlocks = 10;
  static constexpr int64_t kDefaultBlockUs = 100000;

  explicit SampleLateness(int64_t block_us = kDefaultBlockUs) : block_us_(block_us > 0 ? block_us : 1) {}

  /// Forgets the stream (a new one takes over, or the followed one resynchronised).
  void restart() {
    have_ = false;
    holding_ = false;
  }

  /// The lateness in us (>= 0) of a sample stamped `sample_utime_us` on the producer's timeline
  /// that arrived at `arrival_us` on the consumer's monotonic clock. The first sample of a
  /// stream is on time by definition.
  [[nodiscard]] int64_t on_sample(int64_t sample_utime_us, int64_t arrival_us) {
    const int64_t d = saturating_sub(arrival_us, sample_utime_us);  // a forged timestamp may be anything
    int64_t block = arrival_us > 0 ? arrival_us / block_us_ : 0;
    if (!have_) {  // the first sample of the stream
      for (int64_t& m : floor_) m = d;
      block_ = block;
      have_ = true;
      return 0;
    }
    if (block < block_) block = block_;  // the monotonic clock does not go back: a caller's mistake stays in the ring
    if (block - block_ >= 2) {
      // A whole block without a sample (the consumer stalled, or the stream paused): the floor
      // from before stays for one window from now, so that a backlog read after the stall is
      // late by all of it, however much of the ring the backlog overwrites; a floor still held
      // from an earlier stall stays too, if lower (stall upon stall). A stream silent that often
      // carries its floor along, and drift with it: the controller faults such a stream anyway
      // (controller.sample_timeout_s, 0.1 s).
      const int64_t ring = window_floor();
      held_floor_ = holding_ && held_floor_ < ring ? held_floor_ : ring;
      held_until_block_ = block > std::numeric_limits<int64_t>::max() - kBlocks ? block : block + kBlocks;
      holding_ = true;
    }
    if (block - block_ >= kBlocks) {
      for (int64_t& m : floor_) m = d;  // every block of the window ended
      block_ = block;
    }
    for (; block_ < block; ++block_) floor_[slot(block_ + 1)] = d;  // blocks that ended: their slots start again
    int64_t& current = floor_[slot(block_)];
    if (d < current) current = d;
    if (holding_ && block >= held_until_block_) holding_ = false;
    int64_t floor = window_floor();
    if (holding_ && held_floor_ < floor) floor = held_floor_;
    return saturating_sub(d, floor);
  }

 private:
  [[nodiscard]] static int64_t saturating_sub(int64_t a, int64_t b) {
    int64_t out = 0;
    if (!__builtin_sub_overflow(a, b, &out)) return out;
    return b < 0 ? std::numeric_limits<int64_t>::max() : std::numeric_limits<int64_t>::min();
  }
  [[nodiscard]] int64_t window_floor() const {
    int64_t floor = floor_[0];
    for (const int64_t m : floor_) floor = m < floor ? m : floor;
    return floor;
  }
  [[nodiscard]] static int slot(int64_t block) { return static_cast<int>(block % kBlocks); }

  int64_t block_us_;
  bool have_ = false;
  int64_t block_ = 0;             ///< the block of the newest arrival
  int64_t floor_[kBlocks] = {};   ///< per block of arrival time in the window: the smallest d
  bool holding_ = false;          ///< a floor from before a silence still counts:
  int64_t held_floor_ = 0;        ///< this one,
  int64_t held_until_block_ = 0;  ///< until this block of arrival time
};

}  // namespace lucid
