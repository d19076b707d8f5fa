// SPDX-License-Identifier: MIT
#include "lucid/tools/csv.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include "lucid/common/config.hpp"

namespace lucid::tools {
namespace {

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
  if (end != s.c_str() + s.size() || errno == ERANGE) return false;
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
  double last_time = -std::numeric_limits<double>::infinity();
  const auto skip = [&](const std::string& why) {
    ++t.skipped;
    if (t.problems.size() < 5) t.problems.push_back(path + ":" + std::to_string(line_no) + ": " + why);
  };
  std::vector<double> row(t.columns.size());
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto cells = split(line);
    if (cells.size() != t.columns.size()) {
      skip("has " + std::to_string(cells.size()) + " fields, the header has " + std::to_string(t.columns.size()));
      continue;
    }
    bool ok = true;
    for (std::size_t i = 0; i < cells.size() && ok; ++i) {
      if (!parse_number(cells[i], row[i])) {
        skip("column '" + t.columns[i] + "': '" + cells[i] + "' is not a number");
        ok = false;
      }
    }
    if (!ok) continue;
    if (time_index >= 0) {
      const double time = row[static_cast<std::size_t>(time_index)];
      if (!(time > last_time)) {
        skip("time " + std::to_string(time) + " does not increase (previous " + std::to_string(last_time) + ")");
        continue;
      }
      last_time = time;
    }
    for (std::size_t i = 0; i < row.size(); ++i) t.data[i].push_back(row[i]);
    t.lines.push_back(line_no);
  }
  return t;
}

void write_csv(const std::string& path, const CsvTable& table) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) throw ConfigError("cannot write '" + path + "'");
  for (std::size_t i = 0; i < table.columns.size(); ++i)
    std::fprintf(f, "%s%s", i ? "," : "", table.columns[i].c_str());
  std::fputc('\n', f);
  for (std::size_t r = 0; r < table.rows(); ++r) {
    for (std::size_t i = 0; i < table.columns.size(); ++i)
      std::fprintf(f, "%s%.17g", i ? "," : "", table.data[i][r]);  // lossless
    std::fputc('\n', f);
  }
  if (std::fclose(f) != 0) throw ConfigError("error writing '" + path + "'");
}

}  // namespace lucid::tools
