// SPDX-License-Identifier: MIT
// `lucid record`: lcm-logger with a run record. Writes a run_info_t (the run's effective
// configuration, the source revision, the host, this build's type fingerprints) as the first
// event of a new log, then runs lcm-logger --append on the same file (through the queue shim,
// with a large receive buffer: lcm-logger 1.3.1 drops beyond 30 queued messages otherwise).
// It republishes the run record on RUN_INFO until lcm-logger's copy appears in the file, so
// "recording" is printed only once the logger really listens; then runs until SIGINT/SIGTERM
// or --duration, and drains lcm-logger (logger_sync.hpp: a closing copy of the run record,
// awaited in the file) before it stops it. A log that ends with its closing record was
// recorded to the end.
#include <sys/wait.h>
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <lucid/run_info_t.hpp>
#include <memory>
#include <thread>

#include "commands.hpp"
#include "lucid/common/bus.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/common/process.hpp"
#include "lucid/config/config.hpp"
#include "lucid/tools/lcm_log.hpp"
#include "lucid/tools/lcm_schema.hpp"
#include "lucid/tools/logger_sync.hpp"
#include "lucid/tools/run_info.hpp"

namespace lucid::tools {

namespace {

struct RecordArgs {
  std::string output, dir = "runs", name, channels = ".*";
  double duration_s = 0.0;
  bool force = false;
  std::string command_line;
};

int run_record(const RecordArgs& a, const CommonOptions& common, const CliConfig& cli) {
  const std::string path =
      a.output.empty() ? a.dir + "/" + local_time_stamp() + (a.name.empty() ? "" : "-" + a.name) + ".lcmlog" : a.output;
  std::error_code ec;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  if (ec) throw IoError(parent.string(), ec.value(), "create directory");
  if (std::filesystem::exists(path) && !a.force) {
    throw ConfigError("record: '" + path + "' exists (give --force to overwrite, or another name)");
  }
  const run_info_t info = make_run_info("lucid record", a.command_line, common.lcm_url, common.channel_prefix, cli);
  const std::string channel = common.channel_prefix + "RUN_INFO";
  {
    LogWriter w(path);
    w.write_message(info.utime, channel, info);
    w.close();
  }

  const std::string url = lcm_url_with_buffers(common.lcm_url);
  install_stop_signals();
  const pid_t pid = start_logger(executable_dir() + "/liblucid_lcm_queue_shim.so", url, a.channels, path);
  int status = 0;
  const auto logger_alive = [pid, &status] { return waitpid(pid, &status, WNOHANG) == 0; };
  LcmBus bus(url);
  const std::string why_not = await_logger(bus, channel, info, path, logger_alive, stop_requested);
  if (!why_not.empty()) {
    if (!logger_alive()) {
      throw ConfigError("record: lcm-logger exited (" + describe_exit(status) + ") before recording (LCM URL '" + url +
                        "')");
    }
    stop_logger(pid, status);
    throw ConfigError("record: lcm-logger " + why_not + " on '" + url + "' (no multicast route? see docs)");
  }
  std::printf("lucid record: recording %s to %s (revision %s)\n", url.c_str(), path.c_str(), info.git_revision.c_str());
  std::fflush(stdout);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(a.duration_s);
  while (!stop_requested() && logger_alive()) {
    if (a.duration_s > 0 && std::chrono::steady_clock::now() >= deadline) break;
    std::this_thread::sleep_for(kPollInterval);
  }
  if (!logger_alive()) {  // its own process group: not stopped by a terminal's Ctrl-C
    std::fprintf(stderr, "lucid record: lcm-logger exited by itself (%s): %s may lack the end of the run\n",
                 describe_exit(status).c_str(), path.c_str());
    return 1;
  }
  run_info_t closing = info;
  closing.tool += " (closing record)";
  const int signals = stop_signals();
  const std::string why =
      drain_logger(bus, channel, closing, path, logger_alive, [signals] { return stop_signals() > signals; });
  if (!why.empty()) {
    std::fprintf(stderr,
                 "lucid record: lcm-logger did not write the closing run record (%s): %s may lack the "
                 "last messages of the run\n",
                 why.c_str(), path.c_str());
  }
  const bool died = !logger_alive();  // during the drain, not by our SIGINT
  stop_logger(pid, status);
  std::printf("lucid record: %lld events in %s\n", static_cast<long long>(count_events(path)), path.c_str());
  return died ? 1 : 0;
}

}  // namespace

Subcommand add_record_command(CLI::App& parent, const std::string& command_line) {
  auto* app = parent.add_subcommand(
      "record",
      "record every LCM channel with lcm-logger; the run's configuration is the log's first event, and a closing "
      "copy follows everything published before the stop");
  auto args = std::make_shared<RecordArgs>();
  args->command_line = command_line;
  auto common = std::make_shared<CommonOptions>();
  auto config = std::make_shared<SystemConfig>();
  add_common_options(*app, *common);
  auto cli = std::make_shared<CliConfig>(*app, *config, all_sections());
  app->add_option("-o,--output", args->output, "log file (default: DIR/YYYYmmdd-HHMMSS[-NAME].lcmlog)");
  app->add_option("--dir", args->dir, "directory of dated logs")->capture_default_str();
  app->add_option("--name", args->name, "suffix of the dated name, e.g. the experiment");
  app->add_option("--channel", args->channels, "record only channels matching this regex")->capture_default_str();
  app->add_option("--duration", args->duration_s, "stop after this many seconds (0: at SIGINT/SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  app->add_flag("--force", args->force, "overwrite an existing file");
  return {app, [args, common, config, cli] {
            cli->resolve();
            return run_record(*args, *common, *cli);
          }};
}

}  // namespace lucid::tools
