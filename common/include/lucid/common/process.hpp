// SPDX-License-Identifier: MIT
#pragma once
// What every lucid process main shares: common options, logging, stop signals, and the one
// place that turns setup exceptions into a clear message and an exit code.

#include <functional>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace lucid {

struct CommonOptions {
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  std::string channel_prefix;
  std::string log_level = "info";
};

/// Adds --lcm-url, --channel-prefix and --log-level.
void add_common_options(CLI::App& app, CommonOptions& options);

/// Sets spdlog's default logger for process `name` (level from --log-level, then SPDLOG_LEVEL).
void setup_logging(const std::string& name, const std::string& level);

/// Installs SIGINT/SIGTERM handlers that count the signal in a flag (and do nothing else).
void install_stop_signals();
/// Installs `handler` for `signo` (sigaction, nothing blocked while it runs); `restart`: a
/// blocking call it interrupts resumes (SA_RESTART) instead of returning EINTR.
void install_signal_handler(int signo, void (*handler)(int), bool restart);
[[nodiscard]] bool stop_requested();
/// Stop signals (and request_stop() calls) so far: a second one can cut a graceful stop short.
[[nodiscard]] int stop_signals();
/// For tests and for processes that decide to stop by themselves.
void request_stop();

/// The directory of this process's executable (where the build puts its siblings); "." when
/// /proc/self/exe cannot be read.
[[nodiscard]] std::string executable_dir();

/// Runs `argv` (argv[0] a path, not searched in PATH) as a child process and waits for it.
/// Returns its exit status (127 when argv[0] could not be executed), or -1 when no child could
/// be forked or it did not exit normally (a signal).
int run_child(const std::vector<std::string>& argv);

/// Local time as YYYYmmdd-HHMMSS (dated file names).
[[nodiscard]] std::string local_time_stamp();
/// UTC as "YYYY-mm-dd HH:MM:SS" (file headers).
[[nodiscard]] std::string utc_time_text();

/// Parses the command line; --help prints usage and ends the process with 0, a bad option
/// prints CLI11's message and ends it with 2 (through run_process).
void parse_command_line(CLI::App& app, int argc, char** argv);

/// Runs `body`; setup errors (lucid::ConfigError, CLI11 errors) print one line and give 2,
/// a failed write or read (lucid::IoError: disk full, ...) prints "NAME: I/O error: PATH:
/// REASON" and gives 3, any other exception prints one line and gives 1.
int run_process(const std::string& name, const std::function<int()>& body);

}  // namespace lucid
