// SPDX-License-Identifier: MIT
#pragma once
// The numbers of a recorded run (`lucid metrics`), testable without the executable:
//  - estimation: RMSE, MAE, bias, max |error| of an estimate channel against the ground truth
//    (sim_truth_t.f_i, else the load cell: sensor_sample_t.f_i where F_I is valid), matched by
//    seq, from from_s on;
//  - transparency: RMS interaction and human force; with a passive run the ratio controlled /
//    passive RMS f_i (the demo's figure);
//  - sequence: per seq-carrying channel the samples, duplicates, lost and out-of-order seqs, and
//    the estimates and commands missing for SENSOR samples;
//  - latency: SENSOR -> COMMAND of the same seq on the logger's clock (one clock for both; it
//    includes the transport to the logger), percentiles, and deadline misses (> one loop period
//    of the log's recorded configuration, or a given period). Time is seq x loop period.
// Setup-time code (allocates).

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "lucid/tools/csv.hpp"
#include "lucid/tools/lcm_log.hpp"

namespace lucid::analysis {

/// Ordered key/value metrics: the table (9 digits) and the JSON (every digit) hold the same
/// values; a non-finite number is "null" in both.
class MetricsReport {
 public:
  void number(const std::string& key, double v, bool integer = false);
  void text(const std::string& key, const std::string& v);
  [[nodiscard]] std::string json() const { return json_.dump(2) + "\n"; }
  /// The table rows: key and value as printed.
  [[nodiscard]] const std::vector<std::pair<std::string, std::string>>& rows() const { return table_; }
  [[nodiscard]] const nlohmann::ordered_json& values() const { return json_; }

 private:
  std::vector<std::pair<std::string, std::string>> table_;
  nlohmann::ordered_json json_ = nlohmann::ordered_json::object();
};

/// Per channel: what its seqs say about the stream.
struct SeqCount {
  int64_t events = 0, duplicates = 0, out_of_order = 0, first = 0, last = -1;
  std::map<int64_t, int> seen;
};

/// What the metrics need of a log, by seq (the first event of a seq counts).
struct RunLog {
  std::string path;              ///< the log (the report's "input")
  std::string estimate_channel;  ///< the scored channel, prefix included
  std::map<std::string, SeqCount> seqs;
  std::map<int64_t, double> truth_f_i, truth_f_h, load_cell, estimate, sensor_ts_us, command_ts_us, sample_time_s;
  bool sim_truth = false;
  double period_us = 0;  ///< the recorded loop period (RUN_INFO), 0 when unknown
  std::vector<std::string> problems;
  tools::LogDamage damage;
};

/// Reads `path` (channels under `prefix`; the estimate from prefix + estimate_channel).
[[nodiscard]] RunLog read_run_log(const std::string& path, const std::string& prefix,
                                  const std::string& estimate_channel);

struct MetricsOptions {
  double from_s = 0.5;   ///< score from this time after the first sample, s
  double period_us = 0;  ///< the deadline; 0: the recorded loop period, else 200
};

/// The metrics of `run` (and, with `passive`, the transparency ratio) into `report`, keys in
/// a fixed order. Returns
/// false when there is nothing to score (no estimate with a truth, no SIM_TRUTH, no commands).
bool log_metrics(const RunLog& run, const RunLog* passive, const MetricsOptions& options, MetricsReport& report);

/// A CSV's estimation metrics: f_i_est against f_i_true, else the load cell f_i / f_int.
/// Returns false when no row could be scored; throws ConfigError for a missing column.
bool csv_metrics(const tools::CsvTable& table, const std::string& path, double from_s, MetricsReport& report);

/// The damage keys of a log: KEY_bytes, KEY_skipped_bytes, KEY_lost_events.
void damage_keys(MetricsReport& report, const std::string& key, const tools::LogDamage& damage);

}  // namespace lucid::analysis
