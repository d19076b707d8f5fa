// SPDX-License-Identifier: MIT
#pragma once
// A robust reader of LCM log files (the lcm-logger format: per event a big-endian sync word
// 0xEDA1DA01, event number, timestamp in us, channel length, data length, channel, data).
// Unlike lcm::LogFile it survives damage: a bad sync word, implausible lengths (a channel over
// 256 bytes, data over 64 MiB) and a length that runs past the end of the file all resynchronise
// on the next sync word; every such spot is reported with its byte offset, the skipped bytes and
// the events lost are counted (damage()), and every valid event before and after is still read.
// No LCM library needed.

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "lucid/common/file_io.hpp"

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

/// How much of a log the reader had to skip.
struct LogDamage {
  int64_t file_bytes = 0;     ///< bytes read (the file's size at the end)
  int64_t skipped_bytes = 0;  ///< bytes in no valid event (damaged events, garbage)
  int64_t spots = 0;          ///< damaged places (each one problem)
  int64_t lost_events = 0;    ///< events lost, from the gaps in the event numbers (at least 1 per spot)
  [[nodiscard]] bool any() const { return skipped_bytes > 0 || spots > 0; }
  [[nodiscard]] double skipped_fraction() const {
    return file_bytes > 0 ? static_cast<double>(skipped_bytes) / static_cast<double>(file_bytes) : 0.0;
  }
};

/// A log tool (export, metrics, estimate, replay) fails when more than this fraction of the
/// log's bytes was skipped as damaged, unless it was given --allow-damaged.
constexpr double kMaxDamagedFraction = 0.01;
/// Exit code of a log tool whose input was damaged beyond kMaxDamagedFraction.
constexpr int kDamagedLogExitCode = 4;

/// "skipped 105 of 1048576 bytes (0.01 %) at 1 damaged spot, 1 event lost".
[[nodiscard]] std::string describe(const LogDamage& d);

/// The damage check of every log tool: prints nothing for an intact log; else one line on
/// stderr ("TOOL: PATH: damaged log: ...") and returns kDamagedLogExitCode when the loss is
/// over kMaxDamagedFraction without `allow_damaged` (0 otherwise).
[[nodiscard]] int check_damage(const std::string& tool, const std::string& path, const LogDamage& d,
                               bool allow_damaged);

/// The --allow-damaged flag of the log tools (the same help everywhere).
[[nodiscard]] std::string allow_damaged_help();

/// True when `path` is an LCM log: a sync word at its start, or (a damaged start) within its
/// first 64 KiB. False for a text file (a CSV). Throws lucid::ConfigError for a binary file
/// without a sync word (neither a log nor a CSV), naming the path.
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
  /// bytes to the next sync word"); the first 20 damaged spots (damage() counts them all).
  [[nodiscard]] const std::vector<std::string>& problems() const { return problems_; }
  [[nodiscard]] int64_t events() const { return events_; }
  /// What was skipped so far (complete once next() returned false).
  [[nodiscard]] LogDamage damage() const;

 private:
  /// Offset of the next sync word at or after `from` (the file's size if none).
  [[nodiscard]] std::size_t find_sync(std::size_t from) const;
  /// Skips from `start` to the next sync word after it; `what` says why. False at the end.
  bool resync(std::size_t start, const std::string& what);
  std::FILE* file_ = nullptr;
  const uint8_t* data_ = nullptr;  ///< the whole file: mapped, or read into `owned_` (a pipe)
  std::size_t size_ = 0;
  bool mapped_ = false;
  std::vector<uint8_t> owned_;
  bool copy_data_ = true;
  std::string path_;
  std::size_t offset_ = 0;
  int64_t events_ = 0;
  std::vector<std::string> problems_;
  // Damage accounting.
  int64_t skipped_bytes_ = 0;
  int64_t spots_ = 0;
  int64_t lost_events_ = 0;
  int64_t spots_in_gap_ = 0;  ///< damaged spots since the last valid event
  bool have_number_ = false;
  int64_t last_number_ = 0;
};

/// Writes the lcm-logger format (readable by lcm-logplayer, lcm::LogFile, Python's
/// lcm.EventLog and LogReader). Tool code: every write is checked (lucid::FileWriter) and a
/// failure throws lucid::IoError naming the path and the reason.
class LogWriter {
 public:
  /// Creates (or with `append`, extends) `path`.
  explicit LogWriter(const std::string& path, bool append = false);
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
  /// Flushes and closes; throws lucid::IoError if the data could not be written (disk full).
  void close();
  [[nodiscard]] int64_t events() const { return events_; }

 private:
  [[noreturn]] void throw_encode_error(const std::string& channel) const;
  FileWriter file_;
  int64_t events_ = 0;
  std::vector<uint8_t> buffer_;
};

}  // namespace lucid::tools
