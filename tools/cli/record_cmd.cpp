// SPDX-License-Identifier: MIT
// `lucid record`: lcm-logger with a run record. Writes a run_info_t (the run's effective
// configuration, the source revision, the host, this build's type fingerprints) as the first
// event of a new log, then runs lcm-logger --append on the same file (through the queue shim,
// with a large receive buffer: lcm-logger 1.3.1 drops beyond 30 queued messages otherwise).
// It republishes the run record on RUN_INFO until lcm-logger's copy appears in the file, so
// "recording" is printed only once the logger really listens; then runs until SIGINT/SIGTERM
// or --duration, and stops lcm-logger.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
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
  const std::string shim = executable_dir() + "/liblucid_lcm_queue_shim.so";
  const std::string url_arg = "--lcm-url=" + url;
  const std::string channel_arg = "--channel=" + a.channels;
  install_stop_signals();
  const pid_t pid = fork();
  if (pid < 0) throw ConfigError("record: cannot start lcm-logger (fork failed)");
  if (pid == 0) {
    if (std::filesystem::exists(shim)) setenv("LD_PRELOAD", shim.c_str(), 1);
    // Its short -l option is broken in 1.3.1: --lcm-url= only.
    execlp("lcm-logger", "lcm-logger", "--quiet", "--append", url_arg.c_str(), channel_arg.c_str(), path.c_str(),
           static_cast<char*>(nullptr));
    std::fprintf(stderr, "lucid record: cannot run lcm-logger (install liblcm-bin: scripts/setup)\n");
    _exit(127);
  }
  const auto logger_alive = [pid](int& status) { return waitpid(pid, &status, WNOHANG) == 0; };
  int status = 0;
  // Republish the record until the logger's copy is in the file (it flushes every 100 ms).
  LcmBus bus(url);
  const auto started = std::chrono::steady_clock::now();
  bool listening = false;
  while (!listening && !stop_requested()) {
    if (!logger_alive(status)) {
      throw ConfigError("record: lcm-logger exited with status " + std::to_string(WEXITSTATUS(status)) +
                        " before recording (LCM URL '" + url + "')");
    }
    bus.publish(channel, info);
    for (int i = 0; i < 25 && !listening; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      listening = run_info_events(path) >= 2;
    }
    if (std::chrono::steady_clock::now() - started > std::chrono::seconds(10)) {
      kill(pid, SIGINT);
      waitpid(pid, &status, 0);
      throw ConfigError("record: lcm-logger did not log the run record within 10 s on '" + url +
                        "' (no multicast route? see docs)");
    }
  }
  std::printf("lucid record: recording %s to %s (revision %s)\n", url.c_str(), path.c_str(), info.git_revision.c_str());
  std::fflush(stdout);
  const auto deadline = started + std::chrono::duration<double>(a.duration_s);
  while (!stop_requested() && logger_alive(status)) {
    if (a.duration_s > 0 && std::chrono::steady_clock::now() >= deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (logger_alive(status)) {
    kill(pid, SIGINT);
    for (int i = 0; i < 250 && logger_alive(status); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (logger_alive(status)) {
      std::fprintf(stderr, "lucid record: lcm-logger did not stop on SIGINT within 5 s: killing it\n");
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
    }
  } else if (!stop_requested() && !(a.duration_s > 0)) {
    std::fprintf(stderr, "lucid record: lcm-logger exited by itself (status %d)\n", WEXITSTATUS(status));
    return 1;
  }
  LogReader r(path);
  r.copy_data(false);  // counting: no copy of every message (a 10 min log is 2.4 GB)
  LogEvent ev;
  int64_t events = 0;
  while (r.next(ev)) ++events;
  std::printf("lucid record: %lld events in %s\n", static_cast<long long>(events), path.c_str());
  return 0;
}

}  // namespace

Subcommand add_record_command(CLI::App& parent, const std::string& command_line) {
  auto* app = parent.add_subcommand(
      "record", "record every LCM channel with lcm-logger; the run's configuration is the log's first event");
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
