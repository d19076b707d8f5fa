// SPDX-License-Identifier: MIT
#pragma once
// Which sensor samples belong to the stream a consumer follows (docs/SAFETY.md, "streams").
// Every producer draws a nonzero random stream_id at start and numbers its samples 0, 1, 2, ...
// A consumer locks onto the first stream it hears and then refuses:
//   - another stream while the locked one is alive (a second producer, a replay onto a live
//     set): counted as a conflict, never merged;
//   - a forward seq jump larger than the time since the last accepted sample allows (a forged
//     or corrupted seq would otherwise make every real sample "out of order");
//   - old and repeated seqs (out of order, duplicate).
// A refused forward jump is accepted once `confirm_ticks` consecutive seqs continue from it (a
// real gap processed in a burst, e.g. a backlog with a kernel drop). A stream silent for
// `takeover_after_us` is dead: another stream is accepted as a restart (kTakeover), and the same
// stream at any other seq, older ones too, as a resynchronisation (kResync: not a restart, the
// caller treats it as a seq gap). Allocation-free, no I/O, no clock of its own (time is passed
// in): usable on the hot path and on the MCU.

#include <cstdint>

#include "lucid/core/seq_tracker.hpp"

namespace lucid {

/// Forward seq jump always allowed on top of the elapsed time, for samples and for estimates
/// (docs/SAFETY.md): one value for every consumer.
constexpr int64_t kJumpMarginTicks = 50;

struct StreamGuardConfig {
  double rate_hz = 5000.0;                       ///< the producer's sample rate, Hz
  int64_t jump_margin_ticks = kJumpMarginTicks;  ///< forward jump always allowed on top of the elapsed time, ticks
  int64_t takeover_after_us = 500000;            ///< a stream silent this long is dead, us
  int64_t confirm_ticks = 3;                     ///< consecutive seqs that confirm a refused forward jump
};

class StreamGuard {
 public:
  enum class Verdict : uint8_t {
    kFirst,       ///< locked onto this stream
    kNext,        ///< the next seq
    kGap,         ///< newer, some seqs never seen (counted in tracker().lost())
    kTakeover,    ///< the locked stream was dead: locked onto this other one (a restart)
    kResync,      ///< the same stream after its silence, at another seq: a seq gap, not a restart
    kDuplicate,   ///< this seq again
    kOutOfOrder,  ///< older than the newest
    kFutureSeq,   ///< a forward jump the elapsed time cannot explain: refused
    kForeign,     ///< another stream while the locked one is alive: refused, a conflict
    kInvalid,     ///< stream id 0 or a negative seq: refused
  };

  explicit StreamGuard(const StreamGuardConfig& c = StreamGuardConfig{}) : c_(c) {}

  /// Classifies one sample arriving at `now_us` (any monotonic clock, us).
  [[nodiscard]] Verdict observe(int64_t stream_id, int64_t seq, int64_t now_us) {
    if (stream_id == 0 || seq < 0) {
      ++invalid_;
      return Verdict::kInvalid;
    }
    if (!locked_) {
      lock(stream_id, now_us);
      static_cast<void>(tracker_.observe(seq));
      return Verdict::kFirst;
    }
    const bool dead = now_us - last_accept_us_ >= c_.takeover_after_us;
    if (stream_id != stream_id_) {
      if (!dead) {
        ++conflicts_;
        last_conflict_us_ = now_us;
        return Verdict::kForeign;
      }
      ++takeovers_;
      lock(stream_id, now_us);
      static_cast<void>(tracker_.observe(seq));
      return Verdict::kTakeover;
    }
    if (dead && seq - 1 != tracker_.last() && seq != tracker_.last()) {  // seq >= 0: no overflow
      // The stream was silent: resynchronise wherever it is now (older seqs too: a producer
      // that restarted its count under the same id, or a wedge by one absurd seq).
      ++resyncs_;
      tracker_ = SeqTracker{};
      static_cast<void>(tracker_.observe(seq));
      last_accept_us_ = now_us;
      jump_seq_ = -1;
      return Verdict::kResync;
    }
    if (seq > tracker_.last() && !dead) {
      const double elapsed_ticks = static_cast<double>(now_us - last_accept_us_) * 1e-6 * c_.rate_hz;
      // 1.5x the elapsed ticks: the producer's and the consumer's clocks may differ a little.
      const double allowed = static_cast<double>(c_.jump_margin_ticks) + 1.5 * (elapsed_ticks > 0 ? elapsed_ticks : 0);
      if (static_cast<double>(seq - tracker_.last()) > allowed) {
        // Refused, unless it continues a refused jump for confirm_ticks in a row.
        jump_run_ = jump_seq_ >= 0 && seq - 1 == jump_seq_ ? jump_run_ + 1 : 1;
        jump_seq_ = seq;
        if (jump_run_ < c_.confirm_ticks) {
          ++future_;
          return Verdict::kFutureSeq;
        }
        jump_seq_ = -1;  // confirmed: a real gap (counted as lost by the tracker)
      }
    }
    switch (tracker_.observe(seq)) {
      case SeqTracker::Result::kDuplicate:
        return Verdict::kDuplicate;
      case SeqTracker::Result::kOutOfOrder:
        return Verdict::kOutOfOrder;
      case SeqTracker::Result::kGap:
        last_accept_us_ = now_us;
        return Verdict::kGap;
      default:
        last_accept_us_ = now_us;
        return Verdict::kNext;
    }
  }

  /// kFirst, kNext, kGap, kTakeover and kResync: a new sample of the followed stream.
  [[nodiscard]] static bool is_new(Verdict v) {
    return v == Verdict::kFirst || v == Verdict::kNext || v == Verdict::kGap || v == Verdict::kTakeover ||
           v == Verdict::kResync;
  }

  [[nodiscard]] bool locked() const { return locked_; }
  [[nodiscard]] int64_t stream_id() const { return stream_id_; }
  [[nodiscard]] const SeqTracker& tracker() const { return tracker_; }
  [[nodiscard]] int64_t last_accept_us() const { return last_accept_us_; }
  [[nodiscard]] int64_t conflicts() const { return conflicts_; }
  [[nodiscard]] int64_t last_conflict_us() const { return last_conflict_us_; }
  [[nodiscard]] int64_t future_seqs() const { return future_; }
  [[nodiscard]] int64_t invalid() const { return invalid_; }
  [[nodiscard]] int64_t takeovers() const { return takeovers_; }
  [[nodiscard]] int64_t resyncs() const { return resyncs_; }
  /// A conflict within `window_us` before `now_us`.
  [[nodiscard]] bool conflict_recent(int64_t now_us, int64_t window_us) const {
    return last_conflict_us_ != 0 && now_us - last_conflict_us_ < window_us;
  }

 private:
  void lock(int64_t stream_id, int64_t now_us) {
    last_conflict_us_ = 0;  // what was a conflict before is now the stream followed
    jump_seq_ = -1;
    locked_ = true;
    stream_id_ = stream_id;
    tracker_ = SeqTracker{};
    last_accept_us_ = now_us;
  }

  StreamGuardConfig c_;
  bool locked_ = false;
  int64_t stream_id_ = 0;
  SeqTracker tracker_;
  int64_t last_accept_us_ = 0;
  int64_t last_conflict_us_ = 0;
  int64_t conflicts_ = 0;
  int64_t future_ = 0;
  int64_t invalid_ = 0;
  int64_t takeovers_ = 0;
  int64_t resyncs_ = 0;
  int64_t jump_seq_ = -1;  ///< the last refused forward jump (or its continuation)
  int64_t jump_run_ = 0;
};

/// The seq gap a consumer passes on for a new sample of verdict `v`: kGap, the seqs the tracker
/// found missing (`lost_delta`); kResync, beyond any limit, so an engaged controller faults and
/// stays latched; otherwise 0. Shared by lucid-controller and lucid replay.
[[nodiscard]] constexpr int64_t seq_gap_for(StreamGuard::Verdict v, int64_t lost_delta, int64_t max_seq_gap) {
  return v == StreamGuard::Verdict::kGap ? lost_delta : v == StreamGuard::Verdict::kResync ? max_seq_gap + 1 : 0;
}

}  // namespace lucid
