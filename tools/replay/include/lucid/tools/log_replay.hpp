// SPDX-License-Identifier: MIT
#pragma once
// `lucid replay LOG`: a log file read through a LogReplayer, its output written to a new log
// (with the replay's run record right after the recorded one) and/or republished.

#include <cstdint>
#include <functional>
#include <lucid/run_info_t.hpp>
#include <string>
#include <vector>

#include "lucid/tools/lcm_log.hpp"
#include "lucid/tools/replay.hpp"
#include "lucid/tools/republisher.hpp"

namespace lucid::tools {

/// `output`, or by default the input's stem + `suffix` beside it (runs/a.lcmlog ->
/// runs/a.replay.lcmlog). Throws ConfigError when that file is the input itself.
[[nodiscard]] std::string replay_output_path(const std::string& input, const std::string& output,
                                             const std::string& suffix);

/// Where a log replay's configuration starts from.
struct ReplayConfigSource {
  enum class Base { kRecorded, kConfigFiles, kRefused };
  Base base = Base::kConfigFiles;
  run_info_t record{};             ///< the log's run record (kRecorded)
  std::vector<std::string> notes;  ///< damaged records and what was decided about them
};
/// The log's run record (RUN_INFO under `prefix`) unless `ignore_recorded`. A log whose only
/// records are damaged is refused (the replay would silently use another configuration) unless
/// `allow_damaged`: then the config files.
[[nodiscard]] ReplayConfigSource replay_config_source(const std::string& input, const std::string& prefix,
                                                      bool ignore_recorded, bool allow_damaged);

struct LogReplayRun {
  std::vector<std::string> problems;  ///< the log reader's (framing damage)
  LogDamage damage;
  double seconds = 0.0;  ///< wall time of the replay loop
};

/// Replays every event of `input` until its end or until `stop` returns true. `writer` and
/// `republisher` may be null; `info` is written to `writer` on `info_channel` after the first
/// event. The writer is closed at the end (throws lucid::IoError on a write error).
LogReplayRun replay_log_file(const std::string& input, LogReplayer& replayer, LogWriter* writer,
                             Republisher* republisher, const run_info_t& info, const std::string& info_channel,
                             const std::function<bool()>& stop);

}  // namespace lucid::tools
