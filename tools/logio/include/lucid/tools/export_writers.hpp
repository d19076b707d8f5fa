// SPDX-License-Identifier: MIT
#pragma once
// The writers of `lucid export`: every decodable channel of an LCM log, every field, by the
// schema of its type (lcm_schema.hpp).
//  CsvExport: a directory with one CHANNEL.csv per channel. Columns: log_utime_us (the logger's
//       clock), then the fields; fixed arrays as name[0], name[1], ...; strings and
//       variable-length arrays as one quoted cell (elements separated by ';').
//  MatExport: a MATLAB file (MAT 5, compressed; libmatio) with one variable per field,
//       CHANNEL_field, one row per message, in the field's own class (double, single, int8..
//       int64, logical); fixed arrays as rows x N matrices, strings and variable-length arrays
//       as cell arrays; CHANNEL_log_utime_us per channel.
// Both throw IoError (the path and the OS reason) when a file cannot be written completely,
// and ConfigError for a variable name MATLAB cannot hold.

#include <memory>
#include <string>
#include <vector>

#include "lucid/tools/decoded_log.hpp"

namespace lucid::tools {

class CsvExport {
 public:
  /// Creates `dir` (and its parents).
  explicit CsvExport(const std::string& dir);
  CsvExport(const CsvExport&) = delete;
  CsvExport& operator=(const CsvExport&) = delete;
  ~CsvExport();
  void add(const DecodedEvent& e);
  /// Closes every file: throws IoError for the first that could not be written completely.
  void close();
  [[nodiscard]] const std::vector<std::string>& paths() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class MatExport {
 public:
  MatExport();
  MatExport(const MatExport&) = delete;
  MatExport& operator=(const MatExport&) = delete;
  ~MatExport();
  /// Keeps the event's values (in memory until write()).
  void add(const DecodedEvent& e);
  /// Writes every channel kept so far to `path` (through a temporary file, read back and
  /// checked: libmatio reports success on a full disk).
  void write(const std::string& path) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lucid::tools
