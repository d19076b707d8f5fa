// SPDX-License-Identifier: MIT
#pragma once
// Parameter studies: many independent in-process runs on all cores, each finished case
// appended to a CSV at once, so an interrupted sweep resumes where it stopped (cases already
// in the file are not run again). Tool code: throws ConfigError for a file that belongs to
// another sweep or cannot be written.

#include <cstddef>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace lucid::tools {

struct SweepCase {
  std::string id;                            ///< unique, stable across runs (it is the resume key)
  std::vector<std::string> labels;           ///< one per SweepSpec::label_columns
  std::function<std::vector<double>()> run;  ///< one value per SweepSpec::metric_columns
};

struct SweepSpec {
  std::vector<std::string> label_columns;
  std::vector<std::string> metric_columns;
  std::vector<SweepCase> cases;
};

struct SweepRow {
  std::vector<std::string> labels;
  std::vector<double> metrics;
};

struct SweepOutcome {
  std::size_t resumed = 0;               ///< cases found in the file
  std::size_t ran = 0;                   ///< cases run now
  std::vector<std::string> failures;     ///< "case: why" (not written: a rerun retries them)
  std::map<std::string, SweepRow> rows;  ///< every case in the file, by id
};

/// Progress: cases done (resumed ones included), total, seconds since the start.
using SweepProgress = std::function<void(std::size_t done, std::size_t total, double elapsed_s)>;

/// Makes `dir` the home of the sweep `spec`: creates it, and writes DIR/cases.txt (the case ids,
/// one per line), which identifies the sweep. A directory whose cases.txt names other cases is
/// refused (resuming another sweep into it would mix them) unless `fresh`. Throws ConfigError,
/// or IoError when the directory cannot be created.
void claim_sweep_dir(const std::string& dir, const SweepSpec& spec, bool fresh);

/// Runs the cases of `spec` that `csv_path` does not hold yet on `threads` threads. `fresh`
/// discards the file first. A cut last line (a killed sweep) is dropped and rerun.
[[nodiscard]] SweepOutcome run_sweep(const SweepSpec& spec, const std::string& csv_path, unsigned threads, bool fresh,
                                     const SweepProgress& progress);

/// Markdown table of the rows in the order of spec.cases.
[[nodiscard]] std::string sweep_markdown(const SweepSpec& spec, const SweepOutcome& outcome);

/// A progress bar on stderr: redrawn in place on a terminal, a line per 10 % otherwise.
[[nodiscard]] SweepProgress stderr_progress_bar(const std::string& what);

}  // namespace lucid::tools
