// SPDX-License-Identifier: MIT
#pragma once
// The two handshakes of `lucid record` with the lcm-logger it runs, both through the log file:
// - the start: the run record is republished until the logger's copy is in the file, so
//   "recording" is printed only once the logger provably listens;
// - the drain: before the logger is stopped, a closing copy of the run record is published
//   and awaited in the file. lcm-logger writes what it received in order, so every message
//   published before the stop is then logged, however far a loaded machine had let the logger
//   fall behind (a stop used to cut off what it still held in its queue).

#include <sys/types.h>
#include <chrono>
#include <cstdint>
#include <functional>
#include <ios>
#include <lucid/run_info_t.hpp>
#include <string>
#include <vector>

#include "lucid/common/bus.hpp"

namespace lucid::tools {

/// Starts `lcm-logger --append` on `path` for `url` and the channels matching `channels`, with
/// the queue shim at `shim` preloaded when it exists. The logger runs in its own process group,
/// so a terminal's Ctrl-C reaches only the recorder, which drains it first, and it gets SIGTERM
/// should the recorder die. Throws lucid::ConfigError when it cannot be started.
[[nodiscard]] pid_t start_logger(const std::string& shim, const std::string& url, const std::string& channels,
                                 const std::string& path);
/// "status 2" or "killed by signal 9", from a wait status.
[[nodiscard]] std::string describe_exit(int status);
/// SIGINT to a running logger, SIGKILL (with a message) if it has not stopped within
/// kLoggerStopLimit; `status` gets its wait status.
void stop_logger(pid_t pid, int& status);
constexpr std::chrono::seconds kLoggerStopLimit{5};

/// How long the start waits for the logger's copy of the run record.
constexpr std::chrono::seconds kListenLimit{10};

/// Republishes `info` on `channel` every 0.5 s until the logger's copy is in `path` (the
/// second RUN_INFO event; the first was written before the logger started) or `stop()`.
/// Returns "" then, else why not: the logger exited (`logger_alive` false) or kListenLimit
/// passed.
[[nodiscard]] std::string await_logger(Bus& bus, const std::string& channel, const run_info_t& info,
                                       const std::string& path, const std::function<bool()>& logger_alive,
                                       const std::function<bool()>& stop);

/// Events in the log at `path` (read without copying their data).
[[nodiscard]] int64_t count_events(const std::string& path);

/// Searches `path` from byte `from` for `needle`. When it is not there, `from` advances so
/// that the next call reads only what was appended since (minus an overlap of the needle's
/// length less one, so a copy written across two calls is still found). False for a file that
/// cannot be read.
[[nodiscard]] bool appears_after(const std::string& path, const std::vector<uint8_t>& needle, std::streamoff& from);

/// How the drain waits for the closing record: at most `stall` while the log does not grow
/// (a logger that writes nothing while it holds a backlog is stuck), at most `limit` in all.
struct DrainLimits {
  std::chrono::milliseconds stall{std::chrono::seconds(10)};
  std::chrono::milliseconds limit{std::chrono::seconds(60)};
};

/// Publishes `closing` on `channel` and waits until it is in `path` (republished every
/// kRepublishInterval, in case a full socket dropped it). Returns "" once it is there, else why
/// not: the logger exited (`logger_alive` false), `abort()` (a second stop signal), or a limit.
[[nodiscard]] std::string drain_logger(Bus& bus, const std::string& channel, const run_info_t& closing,
                                       const std::string& path, const std::function<bool()>& logger_alive,
                                       const std::function<bool()>& abort, DrainLimits limits = {});

/// How often both handshakes look at the file, and republish their record.
constexpr std::chrono::milliseconds kPollInterval{20};
constexpr std::chrono::milliseconds kRepublishInterval{500};

}  // namespace lucid::tools
