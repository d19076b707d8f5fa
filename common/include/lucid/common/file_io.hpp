// SPDX-License-Identifier: MIT
#pragma once
// Checked file output for setup and tool code: every write, flush, sync and close is checked,
// and the first failure throws lucid::IoError naming the path and the operating system's
// reason ("No space left on device"). A tool that prints "wrote FILE" after these calls
// returned has really written FILE. Not for hot paths (allocates, throws).

#include <cstddef>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <string_view>

namespace lucid {

/// An operating-system failure to write (or read) one file. Not a ConfigError: run_process
/// prints "NAME: I/O error: PATH: REASON (ACTION)" and exits kIoErrorExitCode.
class IoError : public std::runtime_error {
 public:
  /// `error_number`: the errno of the failed call; `action`: what failed ("write", "close").
  IoError(const std::string& path, int error_number, const std::string& action);
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] int error_number() const noexcept { return error_number_; }

 private:
  std::string path_;
  int error_number_;
};

/// Exit code of a process that ended on an IoError (configuration errors exit 2).
constexpr int kIoErrorExitCode = 3;

/// Writes `text` as the whole file `path` (created or truncated): open, write, flush, fsync
/// (regular files) and close, each checked. Throws IoError.
void write_text_file(const std::string& path, std::string_view text);

/// An output file written piece by piece (CSV rows, log events): every write is checked, and
/// close() reports what the buffered writes and the close itself did. Throws IoError.
class FileWriter {
 public:
  enum class Mode { kTruncate, kAppend };
  /// Creates (kTruncate) or extends (kAppend) `path`.
  explicit FileWriter(std::string path, Mode mode = Mode::kTruncate);
  /// Closes without reporting: call close() to know the data is written.
  ~FileWriter();
  FileWriter(const FileWriter&) = delete;
  FileWriter& operator=(const FileWriter&) = delete;

  void write(const void* data, std::size_t size);
  void write(std::string_view text) { write(text.data(), text.size()); }
  /// Hands the buffered data to the operating system (a killed process keeps it).
  void flush();
  /// flush(), fsync (regular files) and fclose. Idempotent; the writer is unusable after it.
  void close();
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] std::size_t bytes_written() const { return bytes_; }

 private:
  std::FILE* file_ = nullptr;
  std::string path_;
  std::size_t bytes_ = 0;
};

}  // namespace lucid
