// SPDX-License-Identifier: MIT
#pragma once
// A robust reader of LCM log files (the lcm-logger format: per event a big-endian sync word
// 0xEDA1DA01, event number, timestamp in us, channel length, data length, channel, data).
// Unlike lcm::LogFile it survives damage: a bad sync word is skipped to the next sync word,
// a cut last event and implausible lengths are reported with their byte offset, and every
// valid event before and after is still read. No LCM library needed.

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace lucid::tools {

struct LogEvent {
  int64_t number = 0;
  int64_t timestamp_us = 0;
  std::string channel;
  std::vector<uint8_t> data;
  int64_t offset = 0;  ///< byte offset of the event's sync word in the file
};

class LogReader {
 public:
  /// Throws std::runtime_error naming the path if it cannot be opened.
  explicit LogReader(const std::string& path);
  ~LogReader();
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;

  /// The next valid event; false at the end of the file.
  bool next(LogEvent& event);

  /// Problems met so far, each with its byte offset ("byte 1234: bad sync word, skipped 17
  /// bytes to the next event").
  [[nodiscard]] const std::vector<std::string>& problems() const { return problems_; }
  [[nodiscard]] int64_t events() const { return events_; }

 private:
  bool read_exact(void* buf, std::size_t n);
  std::FILE* file_ = nullptr;
  std::string path_;
  int64_t offset_ = 0;
  int64_t events_ = 0;
  std::vector<std::string> problems_;
};

}  // namespace lucid::tools
