// SPDX-License-Identifier: MIT
#pragma once
// Replays a recorded run through any estimator (and optionally the controller supervisor and
// law) as fast as the CPU allows: the same cores and the same message conversions as
// lucid-estimator and lucid-controller, so a replay of a lockstep log with its recorded
// configuration reproduces the recorded estimates. No I/O here: the caller reads events and
// gives a sink for the output events (a log file, or LCM for --speed).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "lucid/config/config.hpp"
#include "lucid/tools/csv.hpp"
#include "lucid/tools/lcm_log.hpp"

namespace lucid::tools {

struct ReplayOptions {
  std::string input_prefix;               ///< channel prefix of the recorded run
  std::string output_prefix = "REPLAY_";  ///< prepended to the new channels (ESTIMATE, COMMAND)
  bool controller = false;                ///< also run the supervisor and the law (autostart)
  bool copy_input = true;                 ///< copy every input event to the output (else only its RUN_INFO)
  bool decode_only = false;               ///< read and decode SENSOR, estimate nothing (benchmark baseline)
};

struct ReplayStats {
  int64_t events = 0;           ///< input events
  int64_t samples = 0;          ///< SENSOR samples estimated
  int64_t duplicates = 0;       ///< repeated seqs (lockstep retries): not estimated again
  int64_t out_of_order = 0;     ///< older seqs: skipped
  int64_t lost = 0;             ///< seqs missing between samples
  int64_t undecodable = 0;      ///< SENSOR events that are not sensor_sample_t
  int64_t refused = 0;          ///< samples the live estimator refuses too (docs/SAFETY.md)
  int64_t stream_restarts = 0;  ///< takeovers and resyncs: the filter (and on a takeover the supervisor) restarted
  int64_t commands = 0;         ///< commands computed
  std::vector<std::string> problems;  ///< the first undecodable events, with their position
};

/// "N events, N samples (N lost, ...), N commands in S s: R samples/s" for a replay of `seconds`.
[[nodiscard]] std::string replay_summary(const ReplayStats& stats, double seconds);

/// Output event: log timestamp (us), channel, encoded message.
using EventSink =
    std::function<void(int64_t timestamp_us, const std::string& channel, const uint8_t* data, std::size_t size)>;

class LogReplayer {
 public:
  /// Throws ConfigError for a configuration the estimator or controller refuses.
  LogReplayer(const SystemConfig& config, ReplayOptions options);
  ~LogReplayer();
  LogReplayer(const LogReplayer&) = delete;
  LogReplayer& operator=(const LogReplayer&) = delete;

  /// One input event: copied to `sink` (copy_input), then, for a new SENSOR sample, the new
  /// estimate (and command) with the sample's log timestamp.
  void process(const LogEvent& event, const EventSink& sink);
  [[nodiscard]] const ReplayStats& stats() const;

  struct Impl;  ///< opaque; replay_csv drives it row by row

 private:
  std::unique_ptr<Impl> impl_;
};

/// A CSV recording (columns by sensor_sample_t names, IC2D aliases accepted; `fresh` column
/// optional) through the estimator (and controller): every input column plus f_i_est, var_f_i,
/// nis, status (and f_r_cmd, mode). `problems` receives notes (e.g. the loop rate taken from
/// the file's sample period). Throws ConfigError for a missing t or x_r column.
[[nodiscard]] CsvTable replay_csv(const CsvTable& input, SystemConfig config, bool controller,
                                  const std::string& origin, std::vector<std::string>& notes);

}  // namespace lucid::tools
