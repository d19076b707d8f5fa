// SPDX-License-Identifier: MIT
// `lucid replay LOG|CSV`: a recorded run through any estimator (and with --controller the
// supervisor and law), as fast as the CPU allows (lucid::tools::LogReplayer, replay_csv). The
// configuration starts from the log's run record, then --config files and --section.key
// overrides. A log gives a new log (LOG.replay.lcmlog: every event, REPLAY_RUN_INFO,
// REPLAY_ESTIMATE, REPLAY_COMMAND); a CSV a new CSV. --speed X / --realtime also republish
// (never a command type without --allow-commands: a replay must not drive a robot).
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <lucid/run_info_t.hpp>
#include <memory>

#include "commands.hpp"
#include "lucid/common/bus.hpp"
#include "lucid/common/process.hpp"
#include "lucid/config/config.hpp"
#include "lucid/tools/log_replay.hpp"
#include "lucid/tools/replay.hpp"
#include "lucid/tools/republisher.hpp"
#include "lucid/tools/run_info.hpp"

namespace lucid::tools {

namespace {

struct ReplayArgs {
  std::string input, output, lcm_url, channel_prefix, command_line;
  ReplayOptions options;
  double speed = 0.0;
  bool realtime = false, allow_commands = false, no_output = false, ignore_recorded = false;
  bool new_only = false, allow_damaged = false;
};

int replay_log(const ReplayArgs& a, CliConfig& cli, const SystemConfig& config, const CommonOptions& common) {
  const ReplayConfigSource source = replay_config_source(a.input, a.channel_prefix, a.ignore_recorded, a.allow_damaged);
  for (const auto& n : source.notes) std::fprintf(stderr, "lucid replay: %s: %s\n", a.input.c_str(), n.c_str());
  const bool has_record = source.base == ReplayConfigSource::Base::kRecorded;
  if (source.base == ReplayConfigSource::Base::kRefused) return kDamagedLogExitCode;
  if (has_record) {
    cli.resolve_over(source.record.config_toml, a.input + " (RUN_INFO)");
  } else {
    cli.resolve();
  }
  LogReplayer replayer(config, a.options);
  const std::string out_path = a.no_output ? std::string() : replay_output_path(a.input, a.output, ".replay.lcmlog");
  std::unique_ptr<LogWriter> writer;
  if (!out_path.empty()) writer = std::make_unique<LogWriter>(out_path);
  std::unique_ptr<LcmBus> bus;
  std::unique_ptr<Republisher> pub;
  const double speed = a.realtime ? 1.0 : a.speed;
  if (speed > 0) {
    bus = std::make_unique<LcmBus>(lcm_url_with_buffers(a.lcm_url.empty() ? common.lcm_url : a.lcm_url));
    pub = std::make_unique<Republisher>(*bus, speed, a.allow_commands, stop_requested);
  }
  const run_info_t info =
      make_run_info("lucid replay", a.command_line, pub ? common.lcm_url : "", a.channel_prefix, cli);
  const LogReplayRun run = replay_log_file(a.input, replayer, writer.get(), pub.get(), info,
                                           a.options.output_prefix + a.channel_prefix + "RUN_INFO", stop_requested);
  const ReplayStats& st = replayer.stats();
  for (const auto* problems : {&run.problems, &st.problems}) {
    for (const auto& p : *problems) std::fprintf(stderr, "lucid replay: %s: %s\n", a.input.c_str(), p.c_str());
  }
  std::printf("lucid replay: %s: configuration from %s; model %s%s\n", a.input.c_str(),
              has_record ? "the log's RUN_INFO" : "config files (no run record)", config.estimator.model.c_str(),
              a.options.controller ? (", controller " + config.controller.mode).c_str() : "");
  std::printf("lucid replay: %s\n", replay_summary(st, run.seconds).c_str());
  if (writer)
    std::printf("lucid replay: wrote %s (%lld events)\n", out_path.c_str(), static_cast<long long>(writer->events()));
  if (pub) std::printf("%s", pub->summary("lucid replay").c_str());
  const int damage_rc = check_damage("lucid replay", a.input, run.damage, a.allow_damaged);
  if (st.samples == 0) {
    std::fprintf(stderr, "lucid replay: %s has no %sSENSOR samples\n", a.input.c_str(), a.channel_prefix.c_str());
    return 1;
  }
  return damage_rc;
}

int replay_csv_file(const ReplayArgs& a, CliConfig& cli, const SystemConfig& config) {
  if (a.realtime || a.speed > 0) throw ConfigError("replay: --speed/--realtime republish LCM logs only, not a CSV");
  cli.resolve();
  CsvTable t = read_csv(a.input);
  report_skipped_rows("lucid replay", t, a.input);
  std::vector<std::string> notes;
  const auto start = std::chrono::steady_clock::now();
  const CsvTable out = replay_csv(t, config, a.options.controller, a.input, notes);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (const auto& n : notes) std::printf("lucid replay: %s\n", n.c_str());
  const std::string out_path = a.no_output ? std::string() : replay_output_path(a.input, a.output, ".replay.csv");
  if (!a.no_output) write_csv(out_path, out);
  std::printf("lucid replay: %s: %zu rows, model %s, %.0f rows/s%s%s\n", a.input.c_str(), out.rows(),
              config.estimator.model.c_str(), static_cast<double>(out.rows()) / std::max(seconds, 1e-9),
              a.no_output ? "" : "; wrote ", a.no_output ? "" : out_path.c_str());
  return 0;
}

}  // namespace

Subcommand add_replay_command(CLI::App& parent, const std::string& command_line) {
  auto* app = parent.add_subcommand("replay", "run an estimator (and controller) over a recorded LCM log or CSV");
  auto args = std::make_shared<ReplayArgs>();
  args->command_line = command_line;
  auto common = std::make_shared<CommonOptions>();
  auto config = std::make_shared<SystemConfig>();
  add_common_options(*app, *common);
  auto cli = std::make_shared<CliConfig>(*app, *config, all_sections());
  app->add_option("input", args->input, "LCM log (lcm-logger, lucid record) or CSV (t, x_r, ... columns)")
      ->required()
      ->check(CLI::ExistingFile);
  app->add_option("-o,--output", args->output, "output log/CSV (default: beside the input, *.replay.lcmlog/.csv)");
  app->add_flag("--no-output", args->no_output, "write no output file (with --speed: only republish)");
  app->add_flag("--decode-only", args->options.decode_only,
                "read and decode the samples, estimate nothing (the I/O baseline of scripts/bench replay)");
  app->add_flag("--controller", args->options.controller,
                "also run the supervisor and control law (autostart in controller.mode)");
  app->add_flag("--new-only", args->new_only,
                "output (log and republished) only the new channels and the recorded RUN_INFO, "
                "not a copy of every input event");
  app->add_option("--output-prefix", args->options.output_prefix, "prefix of the new channels")->capture_default_str();
  app->add_flag("--allow-damaged", args->allow_damaged, allow_damaged_help());
  app->add_flag("--ignore-recorded-config", args->ignore_recorded,
                "start from the config files, not from the log's RUN_INFO");
  auto* speed = app->add_option("--speed", args->speed, "also republish on LCM at this multiple of real time")
                    ->check(CLI::PositiveNumber);
  app->add_flag("--realtime", args->realtime, "--speed 1")->excludes(speed);
  app->add_flag("--allow-commands", args->allow_commands,
                "republish command types too (COMMAND, CONTROLLER_REQUEST): only with no robot listening");
  return {app, [app, args, common, config, cli] {
            args->channel_prefix = common->channel_prefix;
            args->options.input_prefix = common->channel_prefix;
            args->options.copy_input = !args->new_only;
            args->lcm_url = app->count("--lcm-url") > 0 ? common->lcm_url : std::string();
            if (args->allow_commands && !(args->realtime || args->speed > 0)) {
              throw ConfigError("replay: --allow-commands only matters with --speed or --realtime");
            }
            install_stop_signals();
            if (is_lcm_log(args->input)) return replay_log(*args, *cli, *config, *common);
            return replay_csv_file(*args, *cli, *config);
          }};
}

}  // namespace lucid::tools
