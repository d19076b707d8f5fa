// SPDX-License-Identifier: MIT
#pragma once
// lucid-estimator as a node on a lucid::Bus: SENSOR in, one estimate_t per sample on ESTIMATE
// (EstimateStream decides what to answer). Warns when the followed stream falls silent and, at
// most once a second, about refused samples. Tests run it on a FakeBus.

#include <cstdint>
#include <functional>
#include <string>

#include "lucid/common/bus.hpp"
#include "lucid/config/config.hpp"
#include "lucid/estimator/node/estimate_stream.hpp"

namespace lucid::estimator {

class EstimatorNode {
 public:
  /// A stream silent this long is reported as dead, us.
  static constexpr int64_t kSilentAfterUs = 100000;

  EstimatorNode(const SystemConfig& config, Bus& bus, const Channels& channels);

  /// Handles traffic for up to `timeout_us`, then reports. The process calls it until stopped.
  void spin_once(int64_t timeout_us);
  /// Runs until `stop()` is true.
  void run(const std::function<bool()>& stop);

  [[nodiscard]] const EstimateStream& estimates() const { return stream_; }
  [[nodiscard]] int64_t source_id() const { return source_id_; }
  [[nodiscard]] bool reported_silent() const { return reported_silent_; }
  /// One line with the node's counters (logged at exit).
  [[nodiscard]] std::string summary() const;

 private:
  void on_sample(const sensor_sample_t& s);
  void report(int64_t now_us);

  Bus& bus_;
  Channels channels_;
  int64_t source_id_;
  EstimateStream stream_;
  int64_t last_report_us_ = 0;
  int64_t reported_refused_ = 0;
  bool reported_silent_ = false;
};

}  // namespace lucid::estimator
