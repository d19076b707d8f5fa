// SPDX-License-Identifier: MIT
#pragma once
// Fixed-bucket histogram of microsecond durations for percentiles on the hot path: memory is
// allocated once at construction, record() never allocates.

#include <algorithm>
#include <cstdint>
#include <vector>

namespace lucid {

class MicrosHistogram {
 public:
  /// Buckets of 1 us from 0 to max_us; larger values land in an overflow bucket.
  explicit MicrosHistogram(int64_t max_us = 100000) : counts_(static_cast<std::size_t>(max_us) + 2, 0) {}

  void record(int64_t us) {
    const auto last = static_cast<int64_t>(counts_.size()) - 1;
    const int64_t bucket = std::clamp<int64_t>(us, 0, last);
    ++counts_[static_cast<std::size_t>(bucket)];
    ++total_;
    max_ = std::max(max_, us);
  }

  [[nodiscard]] int64_t count() const { return total_; }
  [[nodiscard]] int64_t max() const { return total_ ? max_ : 0; }
  /// Smallest bucket value with at least fraction q of the samples at or below it (0 if empty).
  [[nodiscard]] double quantile(double q) const {
    if (total_ == 0) return 0.0;
    const auto target = static_cast<int64_t>(q * static_cast<double>(total_ - 1)) + 1;
    int64_t seen = 0;
    for (std::size_t i = 0; i < counts_.size(); ++i) {
      seen += counts_[i];
      if (seen >= target) return i + 1 == counts_.size() ? static_cast<double>(max_) : static_cast<double>(i);
    }
    return static_cast<double>(max_);
  }
  [[nodiscard]] int64_t count_above(int64_t us) const {
    int64_t n = 0;
    for (std::size_t i = static_cast<std::size_t>(std::max<int64_t>(us + 1, 0)); i < counts_.size(); ++i)
      n += counts_[i];
    return n;
  }

 private:
  std::vector<int64_t> counts_;
  int64_t total_ = 0;
  int64_t max_ = 0;
};

}  // namespace lucid
