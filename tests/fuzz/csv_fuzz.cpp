// SPDX-License-Identifier: MIT
// libFuzzer target for the CSV reader (lucid::tools::read_csv): any file either loads or is a
// ConfigError, never a crash, an out-of-bounds read or another exception (ASan, UBSan). A table
// that loads is consistent (every column has a value per row, source lines increase, the time
// column is finite and strictly increasing, no cell is infinite), and write_csv writes it
// losslessly: read back, it is the same table bit for bit.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_support.hpp"
#include "lucid/common/config_error.hpp"
#include "lucid/tools/csv.hpp"

namespace {

using lucid::fuzz::require;

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0 || (std::isnan(a) && std::isnan(b)); }

void check_table(const lucid::tools::CsvTable& t, const char* time_column) {
  require(t.data.size() == t.columns.size(), "one data vector per column");
  for (const auto& column : t.data) require(column.size() == t.rows(), "every column has a value per row");
  for (std::size_t r = 1; r < t.rows(); ++r) require(t.lines[r] > t.lines[r - 1], "source lines increase");
  require(t.outliers <= t.skipped, "outliers are counted among the skipped rows");
  for (const auto& column : t.data) {
    for (const double v : column) require(!std::isinf(v), "no cell is infinite");
  }
  const int time = t.find({time_column});
  if (time < 0) return;
  const auto& tc = t.data[static_cast<std::size_t>(time)];
  for (std::size_t r = 0; r < tc.size(); ++r) {
    require(std::isfinite(tc[r]), "the time is finite");
    if (r > 0) require(tc[r] > tc[r - 1], "the time increases strictly");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  static lucid::fuzz::InputFile input("csv_in");
  static lucid::fuzz::InputFile output("csv_out");
  lucid::tools::CsvTable table;
  try {
    table = lucid::tools::read_csv(input.write(data, size), "t");
  } catch (const lucid::ConfigError&) {
    return 0;  // refused, with a message: allowed
  }
  check_table(table, "t");
  // Lossless: what write_csv writes reads back as the same table (no time filter: the rows are
  // already the filtered ones).
  lucid::tools::write_csv(output.path(), table);
  const lucid::tools::CsvTable again = lucid::tools::read_csv(output.path(), "");
  require(again.columns == table.columns, "the columns survive write_csv");
  require(again.rows() == table.rows() && again.skipped == 0, "every row survives write_csv");
  for (std::size_t c = 0; c < table.columns.size(); ++c) {
    for (std::size_t r = 0; r < table.rows(); ++r) {
      require(same_bits(again.data[c][r], table.data[c][r]), "every value survives write_csv bit for bit");
    }
  }
  return 0;
}
