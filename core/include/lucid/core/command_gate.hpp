// SPDX-License-Identifier: MIT
#pragma once
// The drive side's acceptance of force commands (docs/SAFETY.md, "commands"): what
// lucid-plant-sim applies today and the hardware bridge and the board apply tomorrow.
//
// A command is applied only when all hold:
//   - it answers this drive's own sample stream (stream_id) and a sample the drive has already
//     published (seq <= newest published): a "future" seq is forged or corrupt, never applied;
//   - it is not older than timeout_ticks when it arrives, and newer than the one in force;
//   - it comes from the controller the gate follows (source_id; another controller may take
//     over only after the followed one was silent for hold_ticks, the stream timeout);
//   - f_r is finite. It is clamped to the drive's own force limit.
// Two different commands for the same sample (a second controller, a forger racing the real
// one) are a conflict: the drive applies zero for hold_ticks, each conflict extends that, and
// conflict_recent() tells the drive's samples to say so (DRIVE_CONFLICT: the controller faults). A command in force for
// timeout_ticks or more without a newer one gives zero force (the drive watchdog); after that
// zero only a command answering a sample published since (which tells the controller that
// the drive is at zero) is applied, so a late controller's backlog never steps the force.
// Allocation-free, no I/O, no clock (time is the drive's tick count): MCU-portable.

#include <cmath>
#include <cstdint>

#include "lucid/core/same_bits.hpp"

namespace lucid {

class CommandGate {
 public:
  enum class Verdict : uint8_t {
    kAccepted,
    kDuplicate,       ///< the command in force again (a lockstep retry)
    kForeignStream,   ///< answers another drive's samples
    kFutureSeq,       ///< answers a sample not published yet: forged or corrupt
    kStale,           ///< older than timeout_ticks, not newer than the one in force, or computed before a watchdog zero
    kNonFinite,       ///< f_r NaN or infinite
    kSourceConflict,  ///< another controller while the followed one is alive
    kContentConflict,  ///< a different command for the sample already answered
    kInvalid,          ///< stream or source id 0, or a negative seq
  };
  static constexpr int kVerdicts = 9;

  /// What the drive applies over the next interval.
  struct Applied {
    double f_r_n;
    bool timeout;  ///< zero for want of a fresh command (watchdog) or after a conflict
  };

  /// `hold_ticks` (>= timeout_ticks): how long a conflict holds zero, and how long the followed
  /// controller must be silent before another may take over.
  CommandGate(int64_t own_stream_id, int64_t timeout_ticks, int64_t hold_ticks, double force_limit_n)
      : stream_id_(own_stream_id),
        timeout_ticks_(timeout_ticks < 1 ? 1 : timeout_ticks),
        hold_ticks_(hold_ticks < timeout_ticks_ ? timeout_ticks_ : hold_ticks),
        limit_n_(force_limit_n) {}

  /// A conflict zero is in force after sample `seq` (the drive's samples carry DRIVE_CONFLICT).
  [[nodiscard]] bool conflict_recent(int64_t seq) const { return seq < conflict_until_seq_; }

  /// The drive published sample `seq` (call before commands answering it can be accepted).
  void published(int64_t seq) { newest_published_ = seq; }

  [[nodiscard]] Verdict offer(int64_t stream_id, int64_t source_id, int64_t seq, double f_r_n) {
    const Verdict v = classify(stream_id, source_id, seq, f_r_n);
    ++counts_[static_cast<int>(v)];
    return v;
  }

  /// The force over the interval after sample `seq` (the newest command at or before it).
  /// Call once per tick, in seq order: a watchdog zero is remembered (see above).
  [[nodiscard]] Applied force_for(int64_t seq) {
    const int64_t age = seq - latest_seq_;
    if (!have_ || seq < conflict_until_seq_ || age < 0 || age >= timeout_ticks_) {
      // The samples after this one say so (DRIVE_TIMEOUT): only their answers re-enable the drive.
      if (have_ && zeroed_after_seq_ < 0) zeroed_after_seq_ = seq;
      return {0.0, true};
    }
    return {latest_f_r_n_, false};
  }

  [[nodiscard]] int64_t count(Verdict v) const { return counts_[static_cast<int>(v)]; }
  /// Commands refused for any reason but a duplicate.
  [[nodiscard]] int64_t rejected() const {
    int64_t n = 0;
    for (int i = 0; i < kVerdicts; ++i) {
      if (i != static_cast<int>(Verdict::kAccepted) && i != static_cast<int>(Verdict::kDuplicate)) n += counts_[i];
    }
    return n;
  }
  [[nodiscard]] int64_t latest_seq() const { return have_ ? latest_seq_ : -1; }
  [[nodiscard]] int64_t source_id() const { return source_id_; }
  [[nodiscard]] int64_t stream_id() const { return stream_id_; }

  [[nodiscard]] static const char* to_string(Verdict v) {
    switch (v) {
      case Verdict::kAccepted:
        return "accepted";
      case Verdict::kDuplicate:
        return "duplicate";
      case Verdict::kForeignStream:
        return "another drive's stream";
      case Verdict::kFutureSeq:
        return "future seq (answers a sample not yet published)";
      case Verdict::kStale:
        return "stale or not newer than the command in force";
      case Verdict::kNonFinite:
        return "non-finite force";
      case Verdict::kSourceConflict:
        return "a second controller";
      case Verdict::kContentConflict:
        return "two different commands for one sample";
      case Verdict::kInvalid:
        return "id 0 or negative seq";
    }
    return "?";
  }

 private:
  [[nodiscard]] Verdict classify(int64_t stream_id, int64_t source_id, int64_t seq, double f_r_n) {
    if (stream_id == 0 || source_id == 0 || seq < 0) return Verdict::kInvalid;
    if (stream_id != stream_id_) return Verdict::kForeignStream;
    if (seq > newest_published_) return Verdict::kFutureSeq;
    if (!std::isfinite(f_r_n)) return Verdict::kNonFinite;
    if (have_ && seq == latest_seq_) {
      if (source_id == source_id_ && same_bits(f_r_n, latest_raw_n_)) return Verdict::kDuplicate;
      conflict_until_seq_ = newest_published_ + hold_ticks_;
      return source_id == source_id_ ? Verdict::kContentConflict : Verdict::kSourceConflict;
    }
    if (newest_published_ - seq >= timeout_ticks_ || (have_ && seq < latest_seq_)) return Verdict::kStale;
    if (zeroed_after_seq_ >= 0 && seq <= zeroed_after_seq_) return Verdict::kStale;  // computed before the zero
    if (source_id_ != 0 && source_id != source_id_) {
      const bool followed_alive = have_ && newest_published_ - latest_seq_ < hold_ticks_;
      if (followed_alive) {
        conflict_until_seq_ = newest_published_ + hold_ticks_;
        return Verdict::kSourceConflict;
      }
    }
    source_id_ = source_id;
    zeroed_after_seq_ = -1;
    have_ = true;
    latest_seq_ = seq;
    latest_raw_n_ = f_r_n;
    latest_f_r_n_ = f_r_n > limit_n_ ? limit_n_ : (f_r_n < -limit_n_ ? -limit_n_ : f_r_n);
    return Verdict::kAccepted;
  }

  int64_t stream_id_;
  int64_t timeout_ticks_;
  int64_t hold_ticks_;
  double limit_n_;
  int64_t newest_published_ = -1;
  int64_t source_id_ = 0;
  bool have_ = false;
  int64_t latest_seq_ = -1;
  double latest_raw_n_ = 0.0;
  double latest_f_r_n_ = 0.0;
  int64_t conflict_until_seq_ = -1;
  int64_t zeroed_after_seq_ = -1;  ///< the drive has applied zero since the interval after this sample
  int64_t counts_[kVerdicts] = {};
};

}  // namespace lucid
