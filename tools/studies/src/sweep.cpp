// SPDX-License-Identifier: MIT
#include "lucid/tools/sweep.hpp"

#include "lucid/tools/parallel.hpp"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

#include "lucid/common/file_io.hpp"
#include "lucid/config/config.hpp"

namespace lucid::tools {

namespace {

std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cur += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cur += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

std::string header_of(const SweepSpec& spec) {
  std::string h = "case";
  for (const auto& c : spec.label_columns) h += "," + csv_cell(c);
  for (const auto& c : spec.metric_columns) h += "," + csv_cell(c);
  return h;
}

std::string format_number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::string row_line(const std::string& id, const std::vector<std::string>& labels,
                     const std::vector<double>& metrics) {
  std::string line = csv_cell(id);
  for (const auto& l : labels) line += "," + csv_cell(l);
  for (const double v : metrics) line += "," + format_number(v);
  return line;
}

/// Reads the rows of an earlier run; drops a cut last line (rewriting the file without it).
void load_existing(const SweepSpec& spec, const std::string& path, SweepOutcome& out) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) return;
  if (!std::filesystem::is_regular_file(status)) {
    throw ConfigError("sweep: " + path + " is not a regular file (a directory or device): cannot resume from it");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return;
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::string text = buffer.str();
  in.close();
  if (text.empty()) return;
  const std::size_t last_newline = text.rfind('\n');
  if (last_newline == std::string::npos || last_newline + 1 != text.size()) {  // cut by a kill
    text.resize(last_newline == std::string::npos ? 0 : last_newline + 1);
    write_text_file(path, text);
  }
  std::istringstream lines(text);
  std::string line;
  if (!std::getline(lines, line)) return;
  if (line != header_of(spec)) {
    throw ConfigError("sweep: " + path + " holds another sweep (header '" + line + "', this sweep '" + header_of(spec) +
                      "'): use another output directory or --fresh");
  }
  const std::size_t want = 1 + spec.label_columns.size() + spec.metric_columns.size();
  int number = 1;
  while (std::getline(lines, line)) {
    ++number;
    const auto cells = split_csv_line(line);
    if (cells.size() != want) {
      throw ConfigError("sweep: " + path + ":" + std::to_string(number) + ": " + std::to_string(cells.size()) +
                        " cells, expected " + std::to_string(want));
    }
    SweepRow row;
    row.labels.assign(cells.begin() + 1, cells.begin() + 1 + static_cast<std::ptrdiff_t>(spec.label_columns.size()));
    for (std::size_t i = 1 + spec.label_columns.size(); i < cells.size(); ++i) {
      row.metrics.push_back(std::strtod(cells[i].c_str(), nullptr));
    }
    out.rows[cells[0]] = row;
  }
}

}  // namespace

SweepOutcome run_sweep(const SweepSpec& spec, const std::string& csv_path, unsigned threads, bool fresh,
                       const SweepProgress& progress) {
  SweepOutcome out;
  if (fresh) std::remove(csv_path.c_str());
  load_existing(spec, csv_path, out);
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < spec.cases.size(); ++i) {
    if (out.rows.count(spec.cases[i].id) > 0) {
      ++out.resumed;
    } else {
      todo.push_back(i);
    }
  }
  std::error_code ec;
  const bool empty = !std::filesystem::exists(csv_path) || std::filesystem::file_size(csv_path, ec) == 0;
  FileWriter f(csv_path, FileWriter::Mode::kAppend);
  if (empty) {
    f.write(header_of(spec) + "\n");
    f.flush();
  }
  const auto start = std::chrono::steady_clock::now();
  const auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  std::mutex m;
  std::size_t done = out.resumed;
  if (progress) progress(done, spec.cases.size(), 0.0);
  std::exception_ptr write_error;  // the first failed write: no more cases start after it
  std::atomic<bool> stop{false};
  const auto run_one = [&](std::size_t k) {
    const SweepCase& c = spec.cases[todo[k]];
    std::vector<double> metrics;
    std::string error;
    try {
      metrics = c.run();
      if (metrics.size() != spec.metric_columns.size()) error = "returned a wrong number of metrics";
    } catch (const std::exception& e) {
      error = e.what();
    }
    const std::lock_guard<std::mutex> lock(m);
    ++done;
    if (!error.empty()) {
      out.failures.push_back(c.id + ": " + error);
    } else {
      try {
        f.write(row_line(c.id, c.labels, metrics) + "\n");
        f.flush();  // a kill loses at most the cases in flight
      } catch (const IoError&) {
        if (!write_error) write_error = std::current_exception();
        stop = true;
        return;
      }
      out.rows[c.id] = {c.labels, metrics};
      ++out.ran;
    }
    if (progress) progress(done, spec.cases.size(), elapsed());
  };
  (void)run_parallel(todo.size(), threads, run_one, [&] { return stop.load(); });
  if (write_error) std::rethrow_exception(write_error);
  f.close();
  // Rows in completion order -> the order of the cases (atomically: a kill keeps the old file).
  const std::string tmp = csv_path + ".tmp";
  std::string sorted = header_of(spec) + "\n";
  for (const auto& c : spec.cases) {
    const auto it = out.rows.find(c.id);
    if (it == out.rows.end()) continue;
    sorted += row_line(c.id, it->second.labels, it->second.metrics) + "\n";
  }
  write_text_file(tmp, sorted);
  if (std::rename(tmp.c_str(), csv_path.c_str()) != 0) throw IoError(csv_path, errno, "replace with " + tmp);
  return out;
}

std::string sweep_markdown(const SweepSpec& spec, const SweepOutcome& outcome) {
  std::string md = "|";
  for (const auto& c : spec.label_columns) md += " " + c + " |";
  for (const auto& c : spec.metric_columns) md += " " + c + " |";
  md += "\n|";
  for (std::size_t i = 0; i < spec.label_columns.size(); ++i) md += "---|";
  for (std::size_t i = 0; i < spec.metric_columns.size(); ++i) md += "---:|";
  md += "\n";
  for (const auto& c : spec.cases) {
    const auto it = outcome.rows.find(c.id);
    if (it == outcome.rows.end()) continue;
    md += "|";
    for (const auto& l : it->second.labels) md += " " + l + " |";
    for (const double v : it->second.metrics) {
      char buf[32];
      std::snprintf(buf, sizeof buf, " %.4g |", v);
      md += buf;
    }
    md += "\n";
  }
  return md;
}

SweepProgress stderr_progress_bar(const std::string& what) {
  const bool tty = isatty(STDERR_FILENO) != 0;
  auto last_decile = std::make_shared<int>(-1);
  return [tty, what, last_decile](std::size_t done, std::size_t total, double elapsed_s) {
    const double frac = total > 0 ? static_cast<double>(done) / static_cast<double>(total) : 1.0;
    const double eta = frac > 0 && done < total ? elapsed_s * (1.0 - frac) / frac : 0.0;
    if (tty) {
      constexpr int kWidth = 30;
      const int filled = static_cast<int>(std::lround(frac * kWidth));
      std::fprintf(stderr, "\r%s [%s%s] %zu/%zu %5.1f s ETA %4.0f s ", what.c_str(), std::string(filled, '#').c_str(),
                   std::string(kWidth - filled, '.').c_str(), done, total, elapsed_s, eta);
      if (done == total) std::fprintf(stderr, "\n");
    } else {
      const int decile = static_cast<int>(std::floor(frac * 10.0));
      if (decile != *last_decile) {
        *last_decile = decile;
        std::fprintf(stderr, "%s: %zu/%zu cases (%3.0f %%), %.1f s\n", what.c_str(), done, total, 100 * frac,
                     elapsed_s);
      }
    }
    std::fflush(stderr);
  };
}

void claim_sweep_dir(const std::string& dir, const SweepSpec& spec, bool fresh) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir, ec.value(), "create directory");
  std::string cases;
  for (const auto& c : spec.cases) cases += c.id + "\n";
  const std::string spec_path = dir + "/cases.txt";
  if (!fresh && std::filesystem::exists(spec_path)) {
    if (!std::filesystem::is_regular_file(spec_path)) {
      throw ConfigError("sweep: " + spec_path + " is not a regular file: use another -o or --fresh");
    }
    std::ifstream in(spec_path);
    std::stringstream buffer;
    buffer << in.rdbuf();
    if (buffer.str() != cases) {
      throw ConfigError("sweep: " + dir + " holds another sweep (its cases.txt differs): use another -o or --fresh");
    }
  }
  write_text_file(spec_path, cases);
}

}  // namespace lucid::tools
