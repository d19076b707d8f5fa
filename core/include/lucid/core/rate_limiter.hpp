// SPDX-License-Identifier: MIT
#pragma once
// A token bucket: at most `burst` events at once and `rate_hz` sustained. Time is passed in
// (us, any monotonic clock). Allocation-free, no I/O.

#include <algorithm>
#include <cstdint>

namespace lucid {

class RateLimiter {
 public:
  RateLimiter(double rate_hz, double burst) : rate_hz_(rate_hz), burst_(std::max(1.0, burst)), tokens_(burst_) {}

  /// True (and one token spent) when an event at `now_us` is within the limit.
  [[nodiscard]] bool allow(int64_t now_us) {
    if (started_) {
      const double dt_s = static_cast<double>(std::max<int64_t>(0, now_us - last_us_)) * 1e-6;
      tokens_ = std::min(burst_, tokens_ + dt_s * rate_hz_);
    }
    started_ = true;
    last_us_ = now_us;
    if (tokens_ < 1.0) {
      ++refused_;
      return false;
    }
    tokens_ -= 1.0;
    return true;
  }

  [[nodiscard]] int64_t refused() const { return refused_; }

 private:
  double rate_hz_;
  double burst_;
  double tokens_;
  bool started_ = false;
  int64_t last_us_ = 0;
  int64_t refused_ = 0;
};

}  // namespace lucid
