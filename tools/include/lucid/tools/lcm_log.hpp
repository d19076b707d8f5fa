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
  std::vector<uint8_t> data;  ///< the message (left empty by a reader with copy_data(false))
  int64_t offset = 0;         ///< byte offset of the event's sync word in the file
  /// The message, valid until the next read: `data`, or (copy_data(false)) the mapped file.
  const uint8_t* bytes = nullptr;
  std::size_t size = 0;
};

/// True when the file starts with an LCM log's sync word (tools take a log or a CSV).
[[nodiscard]] bool is_lcm_log(const std::string& path);

class LogReader {
 public:
  /// Throws std::runtime_error naming the path if it cannot be opened.
  explicit LogReader(const std::string& path);
  ~LogReader();
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;

  /// The next valid event; false at the end of the file.
  bool next(LogEvent& event);
  /// With false, a mapped log's messages are not copied into LogEvent::data: read them through
  /// LogEvent::bytes/size before the next call (the fast path of lucid replay).
  void copy_data(bool copy) { copy_data_ = copy; }

  /// Problems met so far, each with its byte offset ("byte 1234: bad sync word, skipped 17
  /// bytes to the next event").
  [[nodiscard]] const std::vector<std::string>& problems() const { return problems_; }
  [[nodiscard]] int64_t events() const { return events_; }

 private:
  bool read_exact(void* buf, std::size_t n);
  /// The next n bytes: in place in the map, else read into `scratch` (>= n bytes); nullptr
  /// when the file ends first (the offset then stands at the end, like read_exact's).
  const uint8_t* take(std::size_t n, uint8_t* scratch);
  int next_byte();  ///< the byte at offset_ (the caller advances), EOF at the end
  std::FILE* file_ = nullptr;
  const uint8_t* map_ = nullptr;  ///< the whole file, when it is a regular file
  std::size_t map_size_ = 0;
  bool copy_data_ = true;
  std::string path_;
  int64_t offset_ = 0;
  int64_t events_ = 0;
  std::vector<std::string> problems_;
};

/// Writes the lcm-logger format (readable by lcm-logplayer, lcm::LogFile, Python's
/// lcm.EventLog and LogReader). Tool code: throws std::runtime_error naming the path.
class LogWriter {
 public:
  /// Creates (or with `append`, extends) `path`.
  explicit LogWriter(const std::string& path, bool append = false);
  ~LogWriter();
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;

  void write(int64_t timestamp_us, const std::string& channel, const uint8_t* data, std::size_t size);
  /// Encodes an lcm-gen message type and writes it.
  template <class Msg>
  void write_message(int64_t timestamp_us, const std::string& channel, const Msg& msg) {
    const int size = msg.getEncodedSize();
    buffer_.resize(static_cast<std::size_t>(size));
    if (msg.encode(buffer_.data(), 0, size) != size) throw_encode_error(channel);
    write(timestamp_us, channel, buffer_.data(), buffer_.size());
  }
  /// Flushes and closes; throws if any write failed (disk full, ...).
  void close();
  [[nodiscard]] int64_t events() const { return events_; }

 private:
  [[noreturn]] void throw_encode_error(const std::string& channel) const;
  std::FILE* file_ = nullptr;
  std::string path_;
  int64_t events_ = 0;
  bool failed_ = false;
  std::vector<uint8_t> buffer_;
};

}  // namespace lucid::tools
