// SPDX-License-Identifier: MIT
#pragma once
// A linear Kalman filter's covariance depends on which measurement rows it used at each tick,
// never on the measured values. With a periodic sensor schedule (the encoders every tick, the
// IMUs every 12th or 13th) it converges to a periodic steady state, and computing it again at
// every tick is most of the filter's cost on the board (A P Aᵀ and the row-wise Joseph
// updates). CovarianceSchedule remembers the posterior covariance P⁺ at each position of the
// schedule; once a position has given the same P⁺ (within kRelativeTolerance) at
// kConfirmations visits in a row, the filter takes it instead of computing it, and updates the
// state with it:
//   Δx  = P⁺ w,  w = Hᵀ R⁻¹ ν                 (K = P⁺ Hᵀ R⁻¹ for rows with uncorrelated noise)
//   NIS = νᵀ R⁻¹ ν − wᵀ P⁺ w                 (S⁻¹ = R⁻¹ − R⁻¹ H P⁺ Hᵀ R⁻¹, matrix inversion lemma)
// which is the filter's own update in exact arithmetic (KalmanFilter::update_known_posterior).
//
// The position in the schedule (ScheduleKey) is the mask used now, how far into the current run
// of equal masks this tick is, and the two runs before it (mask and length, lengths clamped at
// kMaxRun): enough to tell apart the ticks of an IMU pattern of alternating 12 and 13 ticks.
// Anything not seen before (a dropout, a gated sample, lost samples) finds no confirmed entry:
// the full filter runs on from the previous tick's posterior, and the new position is learned.
// Leaving the schedule also holds the reuse back until kSettleTicks computed ticks in a row
// have matched their confirmed positions. A restart of the filter (new P0) forgets every
// confirmation.
// Portable: fixed capacity, no heap, no I/O.

#include <Eigen/Core>
#include <array>
#include <cstdint>

namespace lucid::estimator {

/// Where a tick is in the measurement schedule.
struct ScheduleKey {
  uint32_t mask = 0;      ///< rows used at this tick
  uint32_t mask1 = 0;     ///< rows of the run before this one
  uint32_t mask2 = 0;     ///< rows of the run before that
  uint16_t position = 0;  ///< ticks into the current run (0: it starts here), clamped
  uint16_t length1 = 0;   ///< length of the run before, clamped
  uint16_t length2 = 0;   ///< length of the run before that, clamped

  [[nodiscard]] bool operator==(const ScheduleKey& o) const {
    return mask == o.mask && mask1 == o.mask1 && mask2 == o.mask2 && position == o.position && length1 == o.length1 &&
           length2 == o.length2;
  }
};

template <typename Scalar, int NX, int Capacity = 48>
class CovarianceSchedule {
 public:
  using Covariance = Eigen::Matrix<Scalar, NX, NX>;
  /// Visits in a row with the same P⁺ (the one first stored) before a position's P⁺ is used:
  /// a covariance still converging drifts by at most the tolerance over this many periods of the
  /// schedule, so what is left of its convergence is a small fraction of the tolerance (with 3,
  /// the bench filter froze 1.5e-3 away from its limit).
  static constexpr int kConfirmations = 32;
  /// Runs longer than this count as this long in a key. A position this far into a run is
  /// never learned: along a long run P⁺ may keep drifting (an IMU dropout: the human force's
  /// variance grows tick by tick), slowly enough to pass any window of confirmations, and a
  /// frozen one would be further off the longer the run lasts. Such ticks compute P⁺.
  static constexpr uint16_t kMaxRun = 32;
  /// After the full filter ran for want of a confirmed position (the schedule was left: a
  /// dropout, a gated sample, lost samples), P⁺ still carries that history for a while, though
  /// the next keys look regular again (they see two runs back). So no P⁺ is taken until this
  /// many computed ticks in a row have matched their confirmed positions; a position that no
  /// longer matches is replaced meanwhile and must be confirmed again.
  static constexpr int kSettleTicks = 64;
  /// "The same P⁺": every |ΔP_ij| <= tolerance · sqrt(P_ii P_jj).
  static constexpr Scalar kRelativeTolerance = Scalar(1e-4);
  /// A mask no filter uses: the history just after a restart.
  static constexpr uint32_t kRestartMask = 0xFFFFFFFFU;

  /// Forgets the history and every confirmation (the filter restarted from a new P0). The
  /// entries stay, to be confirmed again.
  void restart() {
    run_mask_ = mask1_ = mask2_ = kRestartMask;
    run_length_ = length1_ = length2_ = 0;
    for (int i = 0; i < size_; ++i) entries_[i].matches = 0;
    hint_ = -1;
    settled_ = 0;
  }

  /// The key of the coming tick if it uses `mask`.
  [[nodiscard]] ScheduleKey key(uint32_t mask) const {
    ScheduleKey k;
    k.mask = mask;
    if (mask == run_mask_) {
      k.position = clamp(run_length_);
      k.mask1 = mask1_;
      k.length1 = clamp(length1_);
      k.mask2 = mask2_;
      k.length2 = clamp(length2_);
    } else {
      k.position = 0;
      k.mask1 = run_mask_;
      k.length1 = clamp(run_length_);
      k.mask2 = mask1_;
      k.length2 = clamp(length1_);
    }
    return k;
  }

  /// The tick used `mask` (0: no update, e.g. gated or a prediction only).
  void advance(uint32_t mask) {
    if (mask == run_mask_) {
      if (run_length_ < 0xFFFFU) ++run_length_;
      return;
    }
    mask2_ = mask1_;
    length2_ = length1_;
    mask1_ = run_mask_;
    length1_ = run_length_;
    run_mask_ = mask;
    run_length_ = 1;
  }

  /// The confirmed P⁺ at `k`, or nullptr (then the full filter runs).
  [[nodiscard]] const Covariance* confirmed(const ScheduleKey& k) {
    if (settled_ < kSettleTicks) return nullptr;
    const int i = find(k);
    if (i < 0 || entries_[i].matches < kConfirmations) return nullptr;
    return &entries_[i].p;
  }

  /// After a full update at `k` with posterior `p`: a match confirms the entry further, a
  /// difference replaces it (and its confirmations start again).
  /// Every computed tick counts towards (or resets) the settling of kSettleTicks.
  void learn(const ScheduleKey& k, const Covariance& p) {
    const bool settled = learn_position(k, p);
    settled_ = settled ? (settled_ < kSettleTicks ? settled_ + 1 : settled_) : 0;
  }

  [[nodiscard]] int size() const { return size_; }
  /// Positions not learned because every entry was taken by a confirmed one.
  [[nodiscard]] int64_t not_learned() const { return full_; }

 private:
  struct Entry {
    ScheduleKey key;
    Covariance p = Covariance::Zero();
    int matches = 0;
  };

  /// True when `k` was confirmed and `p` matches it.
  bool learn_position(const ScheduleKey& k, const Covariance& p) {
    if (k.position >= kMaxRun) return false;
    int i = find(k);
    if (i < 0) {
      i = free_slot();
      if (i < 0) {
        ++full_;
        return false;
      }
      entries_[i].key = k;
      entries_[i].p = p;
      entries_[i].matches = 0;
      return false;
    }
    Entry& e = entries_[i];
    if (!same(e.p, p)) {
      e.p = p;
      e.matches = 0;
      return false;
    }
    if (e.matches >= kConfirmations) return true;
    ++e.matches;
    return false;
  }

  [[nodiscard]] static uint16_t clamp(uint32_t n) { return static_cast<uint16_t>(n < kMaxRun ? n : kMaxRun); }

  [[nodiscard]] static bool same(const Covariance& a, const Covariance& b) {
    constexpr Scalar kTol2 = kRelativeTolerance * kRelativeTolerance;
    for (int i = 0; i < NX; ++i) {
      for (int j = 0; j < NX; ++j) {
        const Scalar d = a(i, j) - b(i, j);
        if (!(d * d <= kTol2 * a(i, i) * a(j, j))) return false;  // NaN: not the same
      }
    }
    return true;
  }

  /// The entry for `k`: the one after the last found first (a periodic schedule visits its
  /// positions in the same order), then all.
  [[nodiscard]] int find(const ScheduleKey& k) {
    const int next = hint_ + 1 < size_ ? hint_ + 1 : 0;
    if (size_ > 0 && entries_[next].key == k) return hint_ = next;
    for (int i = 0; i < size_; ++i) {
      if (entries_[i].key == k) return hint_ = i;
    }
    return -1;
  }

  /// A new entry, or one not confirmed to replace when all are taken (-1: none).
  [[nodiscard]] int free_slot() {
    if (size_ < Capacity) return size_++;
    for (int n = 0; n < Capacity; ++n) {
      const int i = (victim_ + n) % Capacity;
      if (entries_[i].matches == 0) {
        victim_ = (i + 1) % Capacity;
        return i;
      }
    }
    return -1;
  }

  std::array<Entry, Capacity> entries_{};
  int size_ = 0;
  int hint_ = -1;
  int victim_ = 0;
  int settled_ = 0;  ///< computed ticks in a row that matched their confirmed positions
  uint32_t run_mask_ = kRestartMask;
  uint32_t mask1_ = kRestartMask;
  uint32_t mask2_ = kRestartMask;
  uint32_t run_length_ = 0;
  uint32_t length1_ = 0;
  uint32_t length2_ = 0;
  int64_t full_ = 0;
};

}  // namespace lucid::estimator
