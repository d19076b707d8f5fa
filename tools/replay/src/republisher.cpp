// SPDX-License-Identifier: MIT
#include "lucid/tools/republisher.hpp"

#include <cmath>
#include <thread>

#include "lucid/config/config.hpp"
#include "lucid/tools/lcm_schema.hpp"

namespace lucid::tools {

Republisher::Republisher(Bus& bus, double speed, bool allow_commands)
    : bus_(bus), speed_(speed), allow_commands_(allow_commands) {
  if (!(speed > 0.0) || !std::isfinite(speed)) {
    throw ConfigError("replay: speed " + std::to_string(speed) + " (allowed: a finite multiple of real time > 0)");
  }
}

void Republisher::publish(int64_t ts, const std::string& channel, const uint8_t* data, std::size_t size) {
  const LcmStruct* type = LcmTypeRegistry::embedded().by_fingerprint(message_fingerprint(data, size));
  if (type != nullptr && is_command_type(*type) && !allow_commands_) {
    ++withheld_[channel];
    return;
  }
  if (first_ts_ < 0) {
    first_ts_ = ts;
    start_ = std::chrono::steady_clock::now();
  }
  const auto due =
      start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                   std::chrono::duration<double, std::micro>(static_cast<double>(ts - first_ts_) / speed_));
  if (due > std::chrono::steady_clock::now()) std::this_thread::sleep_until(due);
  if (!bus_.forward(channel, data, size)) ++errors_;
  ++published_;
}

}  // namespace lucid::tools
