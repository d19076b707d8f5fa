// SPDX-License-Identifier: MIT
#pragma once
// Counts gaps, duplicates and reordering in a stream of sequence numbers. Allocation-free,
// no I/O: usable on the hot path and on the MCU.

#include <cstdint>

namespace lucid {

class SeqTracker {
 public:
  enum class Result : uint8_t { kFirst, kNext, kGap, kDuplicate, kOutOfOrder };

  /// Records `seq`; kGap means `seq` is new but some before it were never seen.
  [[nodiscard]] Result observe(int64_t seq) {
    if (!started_) {
      started_ = true;
      last_ = seq;
      ++received_;
      return Result::kFirst;
    }
    if (seq == last_) {
      ++duplicates_;
      return Result::kDuplicate;
    }
    if (seq < last_) {
      ++out_of_order_;
      return Result::kOutOfOrder;
    }
    const int64_t missing = seq - last_ - 1;
    last_ = seq;
    ++received_;
    if (missing > 0) {
      lost_ += missing;
      ++gap_events_;
      return Result::kGap;
    }
    return Result::kNext;
  }

  [[nodiscard]] bool started() const { return started_; }
  [[nodiscard]] int64_t last() const { return last_; }
  [[nodiscard]] int64_t received() const { return received_; }
  [[nodiscard]] int64_t lost() const { return lost_; }  ///< seqs skipped over
  [[nodiscard]] int64_t gap_events() const { return gap_events_; }
  [[nodiscard]] int64_t duplicates() const { return duplicates_; }
  [[nodiscard]] int64_t out_of_order() const { return out_of_order_; }

 private:
  bool started_ = false;
  int64_t last_ = 0;
  int64_t received_ = 0;
  int64_t lost_ = 0;
  int64_t gap_events_ = 0;
  int64_t duplicates_ = 0;
  int64_t out_of_order_ = 0;
};

}  // namespace lucid
