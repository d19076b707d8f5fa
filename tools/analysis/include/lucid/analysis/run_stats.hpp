// SPDX-License-Identifier: MIT
#pragma once
// The run metrics every lucid tool reports, computed one way: RMS and max |x| over a scoring
// window (the transparency numbers: rms_f_i_n, rms_f_h_n, estimate_rmse_n), the transparency
// ratio, and nearest-rank percentiles. Used by lucid-plant-sim's summary, the in-process closed
// loop and `lucid metrics`; the Python module (tools/python/lucid_analysis/metrics.py) is
// checked against these by a test (tests/tools/python_metrics_test). Header-only, no heap in
// RunStats (it runs on the plant's tick path).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace lucid::analysis {

/// Slack at the start of a scoring window: sample times are seq x period, rounded, s.
constexpr double kWindowEpsS = 1e-9;

/// A sample at `t_s` is scored when it is at or after the window start `from_s`.
[[nodiscard]] inline bool in_window(double t_s, double from_s) { return t_s >= from_s - kWindowEpsS; }

/// Count, mean, mean |x|, RMS and max |x| of a signal. A non-finite value makes mean, RMS and
/// max |x| non-finite (NaN, NaN, infinity): a run with a NaN estimate must not look better than
/// it was. nonfinite() counts such values.
class RunStats {
 public:
  void add(double x) {
    ++n_;
    if (!std::isfinite(x)) {
      ++nonfinite_;
      max_abs_ = std::numeric_limits<double>::infinity();
      return;
    }
    sum_ += x;
    sum_abs_ += std::fabs(x);
    sum_sq_ += x * x;
    max_abs_ = std::max(max_abs_, std::fabs(x));
  }

  [[nodiscard]] int64_t count() const { return n_; }
  [[nodiscard]] int64_t nonfinite() const { return nonfinite_; }
  /// NaN when empty or when a value was not finite.
  [[nodiscard]] double rms() const { return ok() ? std::sqrt(sum_sq_ / static_cast<double>(n_)) : nan(); }
  [[nodiscard]] double mean() const { return ok() ? sum_ / static_cast<double>(n_) : nan(); }
  [[nodiscard]] double mean_abs() const { return ok() ? sum_abs_ / static_cast<double>(n_) : nan(); }
  /// 0 when empty.
  [[nodiscard]] double max_abs() const { return max_abs_; }

 private:
  static double nan() { return std::numeric_limits<double>::quiet_NaN(); }
  [[nodiscard]] bool ok() const { return n_ > 0 && nonfinite_ == 0; }
  int64_t n_ = 0;
  int64_t nonfinite_ = 0;
  double sum_ = 0.0;
  double sum_abs_ = 0.0;
  double sum_sq_ = 0.0;
  double max_abs_ = 0.0;
};

/// RMS f_i with the controller over RMS f_i of the same run with the robot passive (thesis §6:
/// 0 is perfectly transparent, 1 is no better than a passive robot). NaN when the passive RMS
/// is not a positive finite number.
[[nodiscard]] inline double transparency_ratio(double rms_controlled_n, double rms_passive_n) {
  if (!(rms_passive_n > 0.0) || !std::isfinite(rms_passive_n)) return std::numeric_limits<double>::quiet_NaN();
  return rms_controlled_n / rms_passive_n;
}

/// Nearest-rank percentile (the smallest value with at least p % of the values at or below
/// it), p in [0, 100]. NaN when empty. Takes a copy: it reorders.
[[nodiscard]] inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double rank = std::ceil(std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(v.size()));
  const std::size_t i = std::min(static_cast<std::size_t>(std::max(rank, 1.0)) - 1, v.size() - 1);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
  return v[i];
}

}  // namespace lucid::analysis
