// SPDX-License-Identifier: MIT
#pragma once
// A sensor sample stream in, an estimate stream out: what lucid-estimator does with each
// sample, without the bus, so the process and `lucid replay` share it and a replay carries
// the same values and status bits as the live run. It follows one stream (docs/SAFETY.md):
// another producer's samples, future seqs and a different sample under a seq already
// answered are refused and counted, never merged; a repeated sample (a lockstep retry) is
// answered with the cached estimate; a takeover or resync restarts the filter; a sample later
// than estimator.stale_after_s after the previous one is marked STALE_INPUT.
// Host side (LCM types); no I/O, no clock of its own, no allocation per sample.

#include <cstdint>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <memory>

#include "lucid/config/config.hpp"
#include "lucid/core/stream_guard.hpp"
#include "lucid/estimator/any_estimator.hpp"

namespace lucid::estimator {

struct EstimateStreamStats {
  int64_t estimates = 0;            ///< new estimates
  int64_t duplicates_answered = 0;  ///< repeated samples answered from the cache
  int64_t rejected = 0;             ///< estimates with STATUS_REJECTED_SAMPLE
  int64_t stale = 0;                ///< estimates with STATUS_STALE_INPUT
  int64_t stream_restarts = 0;      ///< takeovers by a new stream (the filter restarted)
  int64_t refused = 0;              ///< a different sample under a seq already answered
};

class EstimateStream {
 public:
  enum class Action : uint8_t {
    kNone,    ///< nothing to publish (refused, old, or a repeat before any estimate)
    kNew,     ///< estimate() is the estimate of this sample: publish it
    kRepeat,  ///< a repeated sample: estimate() is its cached estimate again, publish it again
  };

  /// Throws ConfigError for a configuration the estimator refuses.
  EstimateStream(const SystemConfig& config, int64_t source_id);

  /// One sample received at `now_us` (any monotonic clock: the process's, or a log's
  /// timestamps); the answer is stamped `utime` (restamp it with stamp() after the step).
  Action on_sample(const sensor_sample_t& s, int64_t now_us, int64_t utime);

  /// The filter step alone, for inputs without a stream (CSV rows): `elapsed_ticks` since the
  /// previous sample. Staleness as on_sample.
  const estimate_t& step(const sensor_sample_t& s, int64_t elapsed_ticks, int64_t utime);

  [[nodiscard]] const estimate_t& estimate() const { return last_; }
  /// Stamps the current estimate's utime (the publisher, after the step).
  void stamp(int64_t utime) { last_.utime = utime; }
  /// The stream guard's verdict on the last sample (kTakeover, kResync: the filter restarted).
  [[nodiscard]] StreamGuard::Verdict last_verdict() const { return verdict_; }
  [[nodiscard]] const StreamGuard& stream() const { return stream_; }
  [[nodiscard]] const EstimateStreamStats& stats() const { return stats_; }
  [[nodiscard]] int64_t filter_resets() const { return estimator_->resets(); }
  /// A tare of the model (AnyEstimator::begin_tare) over the next `samples` samples.
  TareState begin_tare(int64_t samples) { return estimator_->begin_tare(samples); }
  [[nodiscard]] TareReport tare() const { return estimator_->tare(); }
  void cancel_tare() { estimator_->cancel_tare(); }
  /// Every refused sample: another stream, a future seq, an invalid id or seq, a forgery.
  [[nodiscard]] int64_t refused_total() const {
    return stats_.refused + stream_.conflicts() + stream_.future_seqs() + stream_.invalid();
  }

 private:
  std::unique_ptr<AnyEstimator> estimator_;
  AnyOutput out_{};
  int64_t stale_after_us_;
  int64_t source_id_;
  StreamGuard stream_;
  StreamGuard::Verdict verdict_ = StreamGuard::Verdict::kInvalid;
  estimate_t last_{};
  bool have_last_ = false;
  EstimateStreamStats stats_;
};

}  // namespace lucid::estimator
