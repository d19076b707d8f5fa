// SPDX-License-Identifier: MIT
#pragma once
// Writes test logs with LCM's own lcm::LogFile (independent of lucid's LogWriter).

#include <gtest/gtest.h>

#include <cstdint>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

namespace lucid::testing {

/// Any bytes as one event (a foreign or damaged message).
inline void write_raw_event(lcm::LogFile& log, const std::string& channel, std::vector<uint8_t> bytes, int64_t utime) {
  lcm::LogEvent ev{};
  ev.timestamp = utime;
  ev.channel = channel;
  ev.datalen = static_cast<int32_t>(bytes.size());
  ev.data = bytes.data();
  ASSERT_EQ(log.writeEvent(&ev), 0);
}

/// An lcm-gen message as one event.
template <class Msg>
void write_event(lcm::LogFile& log, const std::string& channel, const Msg& msg, int64_t utime) {
  std::vector<uint8_t> buf(static_cast<std::size_t>(msg.getEncodedSize()));
  ASSERT_EQ(msg.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  write_raw_event(log, channel, std::move(buf), utime);
}

}  // namespace lucid::testing
