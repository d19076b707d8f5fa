// SPDX-License-Identifier: MIT
#pragma once
// `lucid replay --speed X`: a log's events republished on a bus, paced by the log clock, and
// never a command type (actuator_cmd_t, controller_request_t, by fingerprint whatever the
// channel) unless allowed: a replay must not drive a robot.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

#include "lucid/common/bus.hpp"

namespace lucid::tools {

class Republisher {
 public:
  /// `speed` > 0: the multiple of real time (1 = as recorded). Throws ConfigError otherwise.
  Republisher(Bus& bus, double speed, bool allow_commands);
  /// Sends one event when its log time (relative to the first event sent) is due.
  void publish(int64_t timestamp_us, const std::string& channel, const uint8_t* data, std::size_t size);
  /// Events not sent because they are of a command type, per channel.
  [[nodiscard]] const std::map<std::string, int64_t>& withheld() const { return withheld_; }
  [[nodiscard]] int64_t published() const { return published_; }
  [[nodiscard]] int64_t errors() const { return errors_; }

 private:
  Bus& bus_;
  double speed_;
  bool allow_commands_;
  int64_t first_ts_ = -1;
  std::chrono::steady_clock::time_point start_;
  std::map<std::string, int64_t> withheld_;
  int64_t published_ = 0;
  int64_t errors_ = 0;
};

}  // namespace lucid::tools
