// SPDX-License-Identifier: MIT
#pragma once
// Which estimate answers which sensor sample, in lucid-controller (docs/SAFETY.md). Every new
// sample of the followed stream is answered exactly once: at once when its estimate came
// first, when the estimator is known to be behind ("estimate lost", until it catches up) or
// when the controller does not wait; else when its estimate arrives, when the next sample
// arrives, or at the wait deadline, whichever is first. Estimates are taken from one estimator
// at a time (a second one while it lives is a conflict; a new one after it fell silent takes
// over), only for the followed stream, not far ahead of the samples, plausible, and not moving
// faster than a strap can. Two different samples or estimates under one seq are conflicts.
// Pure: no bus, no clock of its own (time is passed in), no allocation after construction.

#include <array>
#include <cstdint>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <vector>

#include "lucid/controller/command_message.hpp"
#include "lucid/core/seq_tracker.hpp"
#include "lucid/core/stream_guard.hpp"

namespace lucid::controller {

struct PairingConfig {
  int64_t wait_us = 0;                           ///< how long a sample waits for its estimate (0: never), us
  int64_t estimator_silent_us = 0;               ///< a followed estimator silent this long may be replaced, us
  int64_t jump_margin_ticks = kJumpMarginTicks;  ///< estimates at most this far ahead of the newest sample
  Plausibility bounds{};                         ///< values and step bounds of an estimate
};

class EstimatePairing {
 public:
  /// Samples and estimates kept: 1.6 s at 5 kHz, so a backlog still matches.
  static constexpr std::size_t kRing = 8192;

  struct StoredSample {
    sensor_sample_t sample{};
    int64_t lateness_us = 0;  ///< how late it arrived (lucid::SampleLateness), us
    int64_t seq_gap = 0;      ///< seqs missing before this one (beyond any limit after a resync)
  };
  /// A sample to answer now: a copy, so a later sample in its ring slot cannot change it.
  struct Due {
    StoredSample stored{};
    int64_t arrival_us = 0;  ///< when the sample arrived (for the compute time)
  };
  enum class Repeat : uint8_t {
    kRetry,     ///< the same sample again (a lockstep retry): answer it again if answered
    kConflict,  ///< another sample under a seq already stored: a forger or a second producer
  };
  enum class EstimateVerdict : uint8_t {
    kStored,       ///< a new estimate (any sample it completes is due)
    kOld,          ///< a duplicate or an older one: ignored
    kNewestAgain,  ///< the newest estimate again (a lockstep retry): answer its sample again if answered
    kConflict,     ///< a second estimator, or a different estimate for one sample
    kRejected,     ///< not for the followed stream, far ahead, or malformed
    kImplausible,  ///< refused by the plausibility bounds
  };

  explicit EstimatePairing(const PairingConfig& c);

  /// A new stream took over: forget the old one's samples and estimates.
  void restart();

  /// A seq already stored arrived again.
  [[nodiscard]] Repeat on_repeated_sample(const sensor_sample_t& s) const;
  /// A new sample of the followed stream arrived at `arrival_us` (monotonic). Makes the
  /// waiting one (its estimate late) and possibly this one due.
  void on_new_sample(const sensor_sample_t& s, int64_t arrival_us, int64_t lateness_us, int64_t seq_gap);
  /// An estimate arrived. `stream_id`/`newest_seq`: the followed sample stream (0 when none) and
  /// its newest seq.
  EstimateVerdict on_estimate(const estimate_t& e, int64_t stream_id, int64_t newest_seq, int64_t arrival_us);
  /// The waiting sample is due once its deadline passed.
  void poll(int64_t now_us);
  /// The next sample to answer, oldest first. Drain after every event: at most two become due
  /// per event (the waiting one and the new one); a third is dropped and counted (never
  /// answered: the drive's watchdog then applies zero).
  [[nodiscard]] bool pop_due(Due& out);
  [[nodiscard]] int64_t due_overflows() const { return due_overflows_; }

  [[nodiscard]] const StoredSample& sample(int64_t seq) const { return samples_[slot(seq)]; }
  /// The freshest estimate at or before `s` (nullptr: none). `mismatch`: one was found but it is
  /// of another stream or of another sample under this seq (refused: not this sample's estimate).
  [[nodiscard]] const estimate_t* estimate_for(const sensor_sample_t& s, bool& mismatch) const;

  [[nodiscard]] bool waiting() const { return pending_; }
  [[nodiscard]] int64_t deadline_us() const { return pending_deadline_us_; }
  /// The seq of the last estimate refused as implausible (-1: none).
  [[nodiscard]] int64_t implausible_seq() const { return implausible_seq_; }
  [[nodiscard]] int64_t estimator_id() const { return estimator_id_; }
  [[nodiscard]] const SeqTracker& estimates() const { return estimates_; }
  [[nodiscard]] int64_t conflicts() const { return conflicts_; }
  [[nodiscard]] int64_t last_conflict_us() const { return last_conflict_us_; }
  [[nodiscard]] bool estimate_lost() const { return estimate_lost_; }

 private:
  static std::size_t slot(int64_t seq) { return static_cast<std::size_t>(seq) % kRing; }
  void make_due(const StoredSample& stored, int64_t arrival_us);
  [[nodiscard]] bool steps_plausibly(const estimate_t& e) const;

  PairingConfig c_;
  std::vector<StoredSample> samples_;
  std::vector<estimate_t> estimates_ring_;
  SeqTracker estimates_;
  bool have_estimate_ = false;
  bool pending_ = false;
  int64_t pending_seq_ = 0;
  int64_t pending_arrival_us_ = 0;
  int64_t pending_deadline_us_ = 0;
  bool estimate_lost_ = false;
  int64_t estimator_id_ = 0;
  int64_t last_estimate_us_ = 0;
  int64_t implausible_seq_ = -1;
  int64_t conflicts_ = 0;
  int64_t last_conflict_us_ = 0;
  std::array<Due, 2> due_{};  ///< at most the waiting sample and the new one per event
  std::size_t due_count_ = 0;
  std::size_t due_next_ = 0;
  int64_t due_overflows_ = 0;
};

}  // namespace lucid::controller
