// SPDX-License-Identifier: MIT
#include "lucid/tools/republisher.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <thread>
#include <utility>

#include "lucid/config/config.hpp"
#include "lucid/tools/lcm_schema.hpp"

namespace lucid::tools {

Republisher::Republisher(Bus& bus, double speed, bool allow_commands, std::function<bool()> stop)
    : bus_(bus), speed_(speed), allow_commands_(allow_commands), stop_(std::move(stop)) {
  if (!(speed >= kMinSpeed && speed <= kMaxSpeed)) {  // also NaN
    char allowed[96];
    std::snprintf(allowed, sizeof allowed, "a multiple of real time from %g to %g", kMinSpeed, kMaxSpeed);
    throw ConfigError("replay: --speed " + std::to_string(speed) + " (allowed: " + allowed + ")");
  }
}

bool Republisher::publish(int64_t ts, const std::string& channel, const uint8_t* data, std::size_t size) {
  if (stop_ && stop_()) return false;  // once stopped, nothing more goes out, due or not
  const LcmStruct* type = LcmTypeRegistry::embedded().by_fingerprint(message_fingerprint(data, size));
  if (type != nullptr && is_command_type(*type) && !allow_commands_) {
    ++withheld_[channel];
    return true;
  }
  if (!have_last_) {
    start_ = std::chrono::steady_clock::now();
    have_last_ = true;
  } else {
    int64_t gap = 0;  // both are a file's int64: a damaged one may be anything
    const bool overflow = __builtin_sub_overflow(ts, last_ts_, &gap);
    if (overflow || gap < 0 || gap > kMaxGapUs) {
      ++clock_jumps_;
      if (!overflow && gap > 0 && __builtin_add_overflow(skipped_us_, gap, &skipped_us_)) {
        skipped_us_ = std::numeric_limits<int64_t>::max();
      }
    } else {
      paced_us_ += gap;
    }
  }
  last_ts_ = ts;
  // At most 1e15 us (31 years) after the start: the cast to the clock's nanoseconds cannot overflow.
  const double wait_us = std::min(static_cast<double>(paced_us_) / speed_, 1e15);
  const auto due = start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                std::chrono::duration<double, std::micro>(wait_us));
  for (auto now = std::chrono::steady_clock::now(); due > now; now = std::chrono::steady_clock::now()) {
    if (stop_ && stop_()) return false;
    std::this_thread::sleep_until(std::min(due, now + std::chrono::milliseconds(kStopPollMs)));
  }
  if (!bus_.forward(channel, data, size)) ++errors_;
  ++published_;
  return true;
}

std::string Republisher::summary(const std::string& who) const {
  char line[512];
  std::snprintf(line, sizeof line, "%s: republished %lld events at %gx\n", who.c_str(),
                static_cast<long long>(published_), speed_);
  std::string out = line;
  if (clock_jumps_ > 0) {
    std::snprintf(line, sizeof line,
                  "%s: %lld jump(s) of the log's clock (a gap over %g s, or back) replayed as no gap: %g s not "
                  "waited for\n",
                  who.c_str(), static_cast<long long>(clock_jumps_), static_cast<double>(kMaxGapUs) * 1e-6,
                  static_cast<double>(skipped_us_) * 1e-6);
    out += line;
  }
  for (const auto& [channel, n] : withheld_) {
    std::snprintf(line, sizeof line,
                  "%s: withheld %lld events on %s (a command type; --allow-commands publishes them)\n", who.c_str(),
                  static_cast<long long>(n), channel.c_str());
    out += line;
  }
  return out;
}

}  // namespace lucid::tools
