// SPDX-License-Identifier: MIT
#pragma once
// Numeric CSV tables with a header row, read by column name. Bad rows (wrong field count,
// non-numeric or infinite cells, a time that is not a finite number) are skipped and reported
// with their line and column; NaN is a valid "not available" in a data column. Time outliers
// are skipped and counted: a time that does not increase, and one bad timestamp (a jump of
// over 10 median sample periods that one of the next 8 rows falls back from, or in the last
// row); the rows after an outlier load. A missing required column is an error naming it.
// Setup-time code (throws).

#include <cstddef>
#include <string>
#include <vector>

namespace lucid::tools {

struct CsvTable {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> data;  ///< data[column][row]
  std::vector<std::size_t> lines;         ///< source line of each row (1-based)
  std::size_t skipped = 0;                ///< rows skipped, time outliers included
  std::size_t outliers = 0;               ///< rows skipped for their time (see above)
  std::vector<std::string> problems;      ///< the first few skipped rows (by line), as "file:line: why"

  [[nodiscard]] std::size_t rows() const { return lines.size(); }
  /// Index of the first of `names` present (aliases, e.g. {"xd_r", "v_r"}), or -1.
  [[nodiscard]] int find(const std::vector<std::string>& names) const;
  /// Like find, but throws lucid::ConfigError naming the column and the file's columns.
  [[nodiscard]] std::size_t require(const std::vector<std::string>& names, const std::string& origin) const;
};

/// Column names of a recording, each lucid's own first, then the IC2D dataset's.
namespace columns {
inline const std::vector<std::string> kTime{"t"};
inline const std::vector<std::string> kXr{"x_r"};
inline const std::vector<std::string> kXdR{"xd_r", "v_r"};
inline const std::vector<std::string> kXddR{"xdd_r", "a_r"};
inline const std::vector<std::string> kFr{"f_r"};
inline const std::vector<std::string> kXh{"x_h"};
inline const std::vector<std::string> kXdH{"xd_h", "v_h"};
inline const std::vector<std::string> kXddH{"xdd_h", "a_h"};
inline const std::vector<std::string> kFi{"f_i", "f_int"};
}  // namespace columns

/// Reads `path`. If `time_column` is set (and present), time outliers are skipped (see above).
[[nodiscard]] CsvTable read_csv(const std::string& path, const std::string& time_column = "t");

/// Writes `table` (all columns) losslessly (17 significant digits). Throws lucid::IoError.
void write_csv(const std::string& path, const CsvTable& table);

}  // namespace lucid::tools
