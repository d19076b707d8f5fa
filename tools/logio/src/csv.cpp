// SPDX-License-Identifier: MIT
#include "lucid/tools/csv.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include "lucid/common/file_io.hpp"
#include "lucid/config/config.hpp"

namespace lucid::tools {
namespace {

constexpr std::size_t kListed = 5;        // problems listed (per kind, then the first by line)
constexpr double kMaxJumpPeriods = 10.0;  // a time step over this many median periods is checked
constexpr std::size_t kLookahead = 8;     // rows after a jump that may fall back before it

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r\"");
    const auto e = cell.find_last_not_of(" \t\r\"");
    out.push_back(b == std::string::npos ? std::string{} : cell.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

bool parse_number(const std::string& s, double& v) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  // Overflow is not a number; underflow is (strtod gives the nearest subnormal or zero, and
  // sets ERANGE for it: a value write_csv writes must read back).
  if (end != s.c_str() + s.size() || (errno == ERANGE && std::isinf(v))) return false;
  return true;  // NaN is a valid cell value ("not available")
}

}  // namespace

int CsvTable::find(const std::vector<std::string>& names) const {
  for (const auto& n : names) {
    for (std::size_t i = 0; i < columns.size(); ++i) {
      if (columns[i] == n) return static_cast<int>(i);
    }
  }
  return -1;
}

std::size_t CsvTable::require(const std::vector<std::string>& names, const std::string& origin) const {
  const int i = find(names);
  if (i >= 0) return static_cast<std::size_t>(i);
  std::string wanted, have;
  for (const auto& n : names) wanted += (wanted.empty() ? "" : " or ") + n;
  for (const auto& c : columns) have += (have.empty() ? "" : ", ") + c;
  throw ConfigError(origin + ": missing column " + wanted + " (columns: " + have + ")");
}

CsvTable read_csv(const std::string& path, const std::string& time_column) {
  std::ifstream in(path);
  if (!in) throw ConfigError("cannot read '" + path + "'");
  CsvTable t;
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") != std::string::npos) break;
  }
  if (line_no == 0 || line.find_first_not_of(" \t\r") == std::string::npos) {
    throw ConfigError(path + ": empty file (expected a header row)");
  }
  t.columns = split(line);
  for (std::size_t i = 0; i < t.columns.size(); ++i) {
    if (t.columns[i].empty())
      throw ConfigError(path + ":" + std::to_string(line_no) + ": column " + std::to_string(i + 1) + " has no name");
    for (std::size_t j = 0; j < i; ++j) {
      if (t.columns[j] == t.columns[i])
        throw ConfigError(path + ":" + std::to_string(line_no) + ": column '" + t.columns[i] + "' appears twice");
    }
  }
  t.data.assign(t.columns.size(), {});
  const int time_index = time_column.empty() ? -1 : t.find({time_column});
  std::vector<std::pair<std::size_t, std::string>> problems;  // (line, why), the first few per kind
  const auto skip = [&](std::size_t at_line, const std::string& why, std::size_t& count) {
    ++t.skipped;
    if (++count <= kListed) problems.emplace_back(at_line, path + ":" + std::to_string(at_line) + ": " + why);
  };
  // 1. Every row that has the header's fields and numbers in them.
  std::vector<std::vector<double>> rows;
  std::vector<std::size_t> row_lines;
  std::size_t format_problems = 0;
  std::vector<double> row(t.columns.size());
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto cells = split(line);
    if (cells.size() != t.columns.size()) {
      skip(line_no,
           "has " + std::to_string(cells.size()) + " fields, the header has " + std::to_string(t.columns.size()),
           format_problems);
      continue;
    }
    bool ok = true;
    for (std::size_t i = 0; i < cells.size() && ok; ++i) {
      const std::string where = "column " + std::to_string(i + 1) + " '" + t.columns[i] + "': '" + cells[i] + "' ";
      if (!parse_number(cells[i], row[i])) {
        skip(line_no, where + "is not a number", format_problems);
        ok = false;
      } else if (std::isinf(row[i]) || (static_cast<int>(i) == time_index && std::isnan(row[i]))) {
        // NaN is a valid "not available" in a data column; infinities and a time without a
        // value are not.
        skip(line_no, where + "is not a finite number" + (std::isnan(row[i]) ? " (the time must be)" : ""),
             format_problems);
        ok = false;
      }
    }
    if (!ok) continue;
    rows.push_back(row);
    row_lines.push_back(line_no);
  }
  // 2. Time: not increasing, or an implausible jump ahead that later rows fall back from (a
  // single bad timestamp), is an outlier; the rows after it load.
  std::vector<bool> keep(rows.size(), true);
  if (time_index >= 0) {
    const auto ti = static_cast<std::size_t>(time_index);
    std::vector<double> steps;
    for (std::size_t k = 1; k < rows.size(); ++k) {
      const double d = rows[k][ti] - rows[k - 1][ti];
      if (d > 0) steps.push_back(d);
    }
    double median_dt = 0.0;
    if (!steps.empty()) {
      std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2), steps.end());
      median_dt = steps[steps.size() / 2];
    }
    std::size_t time_problems = 0;
    double last_time = -std::numeric_limits<double>::infinity();
    std::size_t last_line = 0;
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const double time = rows[k][ti];
      char text[320];
      if (!(time > last_time)) {
        std::snprintf(text, sizeof text, "time %.9g does not increase (previous row, line %zu: %.9g): skipped", time,
                      last_line, last_time);
        skip(row_lines[k], text, time_problems);
        ++t.outliers;
        keep[k] = false;
        continue;
      }
      if (!std::isfinite(last_time)) {
        // The first row has no previous one: an outlier when most of the next rows are earlier.
        std::size_t earlier = 0, seen = 0;
        for (std::size_t r = k + 1; r < rows.size() && r <= k + kLookahead; ++r, ++seen) {
          earlier += rows[r][ti] < time ? 1 : 0;
        }
        if (2 * earlier > seen) {
          std::snprintf(text, sizeof text, "time %.9g is an outlier: %zu of the next %zu rows are earlier: skipped",
                        time, earlier, seen);
          skip(row_lines[k], text, time_problems);
          ++t.outliers;
          keep[k] = false;
          continue;
        }
      }
      const double jump = time - last_time;
      if (median_dt > 0 && k > 0 && std::isfinite(last_time) && jump > kMaxJumpPeriods * median_dt) {
        // A gap in the recording, or one bad timestamp: the following rows tell.
        std::size_t back = 0;
        for (std::size_t r = k + 1; r < rows.size() && r <= k + kLookahead && back == 0; ++r) {
          if (rows[r][ti] > last_time && rows[r][ti] < time) back = r;
        }
        if (back > 0 || k + 1 == rows.size()) {
          std::snprintf(text, sizeof text,
                        "time %.9g is an outlier: %.3g s (%.3g median periods of %.3g s) after line %zu%s: skipped",
                        time, jump, jump / median_dt, median_dt, last_line,
                        back > 0 ? (", and line " + std::to_string(row_lines[back]) + " is earlier again").c_str()
                                 : ", in the last row");
          skip(row_lines[k], text, time_problems);
          ++t.outliers;
          keep[k] = false;
          continue;
        }
      }
      last_time = time;
      last_line = row_lines[k];
    }
  }
  for (std::size_t k = 0; k < rows.size(); ++k) {
    if (!keep[k]) continue;
    for (std::size_t i = 0; i < rows[k].size(); ++i) t.data[i].push_back(rows[k][i]);
    t.lines.push_back(row_lines[k]);
  }
  std::stable_sort(problems.begin(), problems.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (std::size_t i = 0; i < problems.size() && i < kListed; ++i) t.problems.push_back(problems[i].second);
  return t;
}

void write_csv(const std::string& path, const CsvTable& table) {
  FileWriter f(path);
  std::string line;
  for (std::size_t i = 0; i < table.columns.size(); ++i) line += (i ? "," : "") + table.columns[i];
  line += '\n';
  f.write(line);
  char cell[40];
  for (std::size_t r = 0; r < table.rows(); ++r) {
    line.clear();
    for (std::size_t i = 0; i < table.columns.size(); ++i) {
      std::snprintf(cell, sizeof cell, "%s%.17g", i ? "," : "", table.data[i][r]);  // lossless
      line += cell;
    }
    line += '\n';
    f.write(line);
  }
  f.close();
}

}  // namespace lucid::tools
