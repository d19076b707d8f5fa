// SPDX-License-Identifier: MIT
#pragma once
// `lucid replay --speed X`: a log's events republished on a bus, paced by the log clock, and
// never a command type (actuator_cmd_t, controller_request_t, by fingerprint whatever the
// channel) unless allowed: a replay must not drive a robot.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "lucid/common/bus.hpp"

namespace lucid::tools {

class Republisher {
 public:
  /// `speed`: the multiple of real time (1 = as recorded), kMinSpeed to kMaxSpeed; throws
  /// ConfigError otherwise. `stop` (may be empty) is asked while waiting for an event's time, at
  /// least every kStopPollMs: when it says stop, the event is not sent (Ctrl-C during a long
  /// gap of a slow replay ends it at once, not after the gap).
  Republisher(Bus& bus, double speed, bool allow_commands, std::function<bool()> stop = {});
  static constexpr double kMinSpeed = 1e-3;
  static constexpr double kMaxSpeed = 1e9;
  static constexpr int kStopPollMs = 50;
  /// A gap between two events' log times longer than this, or a log time that goes back, is a
  /// jump of the recorder's clock (an NTP step) or damage, not a pause to wait out: it is paced
  /// as no gap at all and counted. 10 s: longer than any pause of a running set.
  static constexpr int64_t kMaxGapUs = 10'000'000;

  /// Sends one event when due: the log-time gaps since the first event sent, each taken as
  /// zero when it is a clock jump (kMaxGapUs), divided by the speed.
  /// Returns false when `stop` says stop, before or while waiting (the event was not sent).
  bool publish(int64_t timestamp_us, const std::string& channel, const uint8_t* data, std::size_t size);
  /// Events not sent because they are of a command type, per channel.
  [[nodiscard]] const std::map<std::string, int64_t>& withheld() const { return withheld_; }
  [[nodiscard]] int64_t published() const { return published_; }
  [[nodiscard]] int64_t errors() const { return errors_; }
  /// Clock jumps in the log (forward beyond kMaxGapUs, or back) and the log time they skipped.
  [[nodiscard]] int64_t clock_jumps() const { return clock_jumps_; }
  [[nodiscard]] int64_t skipped_us() const { return skipped_us_; }
  /// What was sent, withheld and not waited for, one line each, each starting with `who`.
  [[nodiscard]] std::string summary(const std::string& who) const;

 private:
  Bus& bus_;
  double speed_;
  bool allow_commands_;
  std::function<bool()> stop_;
  bool have_last_ = false;
  int64_t last_ts_ = 0;   ///< the log time of the last event sent
  int64_t paced_us_ = 0;  ///< log time since the first event, without the clock jumps
  int64_t clock_jumps_ = 0;
  int64_t skipped_us_ = 0;
  std::chrono::steady_clock::time_point start_;
  std::map<std::string, int64_t> withheld_;
  int64_t published_ = 0;
  int64_t errors_ = 0;
};

}  // namespace lucid::tools
