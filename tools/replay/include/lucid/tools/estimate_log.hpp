// SPDX-License-Identifier: MIT
#pragma once
// `lucid estimate LOG`: the configured estimator (any model) over the SENSOR events of an LCM
// log, stepped by the sample sequence (a gap is a multi-tick prediction); duplicates and
// out-of-order samples skipped. The result is a table for `lucid metrics` and plots. Setup-time
// code (allocates, throws).

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "lucid/config/config.hpp"
#include "lucid/tools/csv.hpp"
#include "lucid/tools/lcm_log.hpp"

namespace lucid::tools {

/// The first this many undecodable SENSOR events are listed in LogEstimate::problems.
inline constexpr int64_t kListedUndecodable = 5;

struct LogEstimate {
  /// t (s since the first sample), seq, the sensor fields (NaN where not valid), f_i, f_i_est,
  /// var_f_i, f_i_true (SIM_TRUTH of the same seq, else NaN); `lines` holds event numbers.
  CsvTable table;
  int64_t lost = 0;                               ///< seqs missing between samples
  int64_t duplicates = 0;                         ///< repeated seqs (not estimated again)
  int64_t undecodable = 0;                        ///< SENSOR events that are not sensor_sample_t
  std::map<std::string, int64_t> other_channels;  ///< events per channel that is neither SENSOR nor SIM_TRUTH
  std::vector<std::string> problems;              ///< the log reader's, then the first undecodable events
  LogDamage damage;
  int64_t events = 0;  ///< events read
};

/// Throws ConfigError for a configuration the estimator refuses, or a log without a
/// decodable `prefix`SENSOR event.
[[nodiscard]] LogEstimate estimate_log(const std::string& path, const SystemConfig& config, const std::string& prefix);

}  // namespace lucid::tools
