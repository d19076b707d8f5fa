// SPDX-License-Identifier: MIT
// `lucid replay LOG|CSV`: a recorded run through any estimator (and with --controller the
// supervisor and law), as fast as the CPU allows. The configuration starts from the one the
// log was recorded with (its RUN_INFO), then --config files and --section.key overrides; a log
// without a run record (or a CSV) starts from config/bench.toml.
//  LOG -> a new log (default LOG.replay.lcmlog) with every original event, REPLAY_RUN_INFO,
//         and REPLAY_ESTIMATE (REPLAY_COMMAND) beside ESTIMATE (COMMAND).
//  CSV -> a new CSV (default CSV.replay.csv): every input column + f_i_est, var_f_i, nis,
//         status (+ f_r_cmd, mode).
// --speed X / --realtime also republishes the output stream on LCM, paced by the log clock.
// Events of command types (actuator_cmd_t, controller_request_t: by fingerprint, whatever the
// channel) are never republished without --allow-commands: a replay must not drive a robot.
// A live controller that hears replayed SENSOR samples faults on their age (max_sample_age_s).
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <lcm/lcm-cpp.hpp>
#include <lucid/run_info_t.hpp>
#include <map>
#include <memory>
#include <thread>

#include "commands.hpp"
#include "lucid/common/bus.hpp"
#include "lucid/common/config.hpp"
#include "lucid/common/process.hpp"
#include "lucid/tools/csv.hpp"
#include "lucid/tools/lcm_log.hpp"
#include "lucid/tools/lcm_schema.hpp"
#include "lucid/tools/replay.hpp"
#include "lucid/tools/run_info.hpp"

namespace lucid::tools {

namespace {

struct ReplayArgs {
  std::string input, output, output_prefix = "REPLAY_", lcm_url;
  double speed = 0.0;
  bool realtime = false, allow_commands = false, controller = false, no_output = false, ignore_recorded = false;
  bool decode_only = false, new_only = false, allow_damaged = false;
  std::string channel_prefix, command_line;
};

std::string beside(const std::string& input, const std::string& suffix) {
  std::filesystem::path p(input);
  const std::string stem = p.stem().string();
  return (p.parent_path() / (stem + suffix)).string();
}

/// The run record of a log, if its first events hold one (prefix: the run's channel prefix).
/// A damaged record is skipped for a later intact copy (lucid record logs it more than once);
/// `damaged` receives a line per damaged one.
bool recorded_run_info(const std::string& path, const std::string& prefix, run_info_t& info,
                       std::vector<std::string>& damaged) {
  LogReader r(path);
  LogEvent ev;
  for (int i = 0; i < 16 && r.next(ev); ++i) {
    if (ev.channel != prefix + "RUN_INFO") continue;
    std::string error;
    if (decode_run_info(ev.data.data(), ev.data.size(), info, error)) return true;
    damaged.push_back("RUN_INFO at event " + std::to_string(ev.number) + " (byte " + std::to_string(ev.offset) +
                      ") is damaged: " + error);
  }
  return false;
}

/// Republishes on LCM, paced by the log clock / speed, withholding command types.
class Republisher {
 public:
  Republisher(const std::string& url, double speed, bool allow_commands)
      : lcm_(lcm_url_with_buffers(url)), speed_(speed), allow_commands_(allow_commands) {
    if (!lcm_.good()) throw ConfigError("replay: cannot open LCM on '" + url + "'");
  }
  void publish(int64_t ts, const std::string& channel, const uint8_t* data, std::size_t size) {
    const LcmStruct* type = LcmTypeRegistry::embedded().by_fingerprint(message_fingerprint(data, size));
    if (type != nullptr && is_command_type(*type) && !allow_commands_) {
      ++withheld_[channel];
      return;
    }
    if (first_ts_ < 0) {
      first_ts_ = ts;
      start_ = std::chrono::steady_clock::now();
    }
    const auto due =
        start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                     std::chrono::duration<double, std::micro>(static_cast<double>(ts - first_ts_) / speed_));
    if (due > std::chrono::steady_clock::now()) std::this_thread::sleep_until(due);
    if (lcm_.publish(channel, data, static_cast<unsigned int>(size)) != 0) ++errors_;
    ++published_;
  }
  [[nodiscard]] const std::map<std::string, int64_t>& withheld() const { return withheld_; }
  [[nodiscard]] int64_t published() const { return published_; }
  [[nodiscard]] int64_t errors() const { return errors_; }

 private:
  lcm::LCM lcm_;
  double speed_;
  bool allow_commands_;
  int64_t first_ts_ = -1;
  std::chrono::steady_clock::time_point start_;
  std::map<std::string, int64_t> withheld_;
  int64_t published_ = 0, errors_ = 0;
};

int replay_log(const ReplayArgs& a, CliConfig& cli, const SystemConfig& config_ref, const CommonOptions& common) {
  run_info_t recorded{};
  std::vector<std::string> damaged_records;
  const bool has_record = !a.ignore_recorded && recorded_run_info(a.input, a.channel_prefix, recorded, damaged_records);
  for (const auto& d : damaged_records) std::fprintf(stderr, "lucid replay: %s: %s\n", a.input.c_str(), d.c_str());
  if (!has_record && !damaged_records.empty()) {
    if (!a.allow_damaged) {
      std::fprintf(stderr,
                   "lucid replay: %s: the run record is damaged: not replaying with another configuration "
                   "(--ignore-recorded-config or --allow-damaged replay with the config files)\n",
                   a.input.c_str());
      return kDamagedLogExitCode;
    }
    std::fprintf(stderr,
                 "lucid replay: %s: the run record is damaged: replaying with the config files (--allow-damaged)\n",
                 a.input.c_str());
  }
  if (has_record) {
    cli.resolve_over(recorded.config_toml, a.input + " (RUN_INFO)");
  } else {
    cli.resolve();
  }
  const SystemConfig& config = config_ref;
  ReplayOptions o;
  o.input_prefix = a.channel_prefix;
  o.output_prefix = a.output_prefix;
  o.controller = a.controller;
  o.decode_only = a.decode_only;
  o.copy_input = !a.new_only;
  LogReplayer replayer(config, o);
  const std::string out_path =
      a.no_output ? std::string() : (a.output.empty() ? beside(a.input, ".replay.lcmlog") : a.output);
  std::unique_ptr<LogWriter> writer;
  if (!out_path.empty()) {
    if (std::filesystem::exists(out_path) && std::filesystem::equivalent(out_path, a.input)) {
      throw ConfigError("replay: the output '" + out_path + "' is the input");
    }
    writer = std::make_unique<LogWriter>(out_path);
  }
  std::unique_ptr<Republisher> pub;
  const double speed = a.realtime ? 1.0 : a.speed;
  if (speed > 0)
    pub = std::make_unique<Republisher>(a.lcm_url.empty() ? common.lcm_url : a.lcm_url, speed, a.allow_commands);

  const run_info_t info =
      make_run_info("lucid replay", a.command_line, pub ? common.lcm_url : "", a.channel_prefix, cli);
  EventSink sink;
  if (writer || pub)
    sink = [&](int64_t ts, const std::string& channel, const uint8_t* data, std::size_t size) {
      if (writer) writer->write(ts, channel, data, size);
      if (pub) pub->publish(ts, channel, data, size);
    };
  LogReader reader(a.input);
  reader.copy_data(false);  // events are used before the next read: no copies
  LogEvent ev;
  bool wrote_info = false;
  const auto start = std::chrono::steady_clock::now();
  while (reader.next(ev) && !stop_requested()) {
    replayer.process(ev, sink);
    if (!wrote_info && writer) {  // right after the original record (or the first event)
      writer->write_message(ev.timestamp_us, a.output_prefix + a.channel_prefix + "RUN_INFO", info);
      wrote_info = true;
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (writer) writer->close();
  for (const auto& p : reader.problems()) std::fprintf(stderr, "lucid replay: %s: %s\n", a.input.c_str(), p.c_str());
  const ReplayStats& st = replayer.stats();
  for (const auto& p : st.problems) std::fprintf(stderr, "lucid replay: %s: %s\n", a.input.c_str(), p.c_str());
  std::printf("lucid replay: %s: configuration from %s; model %s%s\n", a.input.c_str(),
              has_record ? "the log's RUN_INFO" : "config files (no run record)", config.estimator.model.c_str(),
              a.controller ? (", controller " + config.controller.mode).c_str() : "");
  std::printf(
      "lucid replay: %lld events, %lld samples (%lld lost, %lld duplicates, %lld out of order, %lld undecodable, "
      "%lld refused), %lld commands in %.3f s: %.0f samples/s\n",
      static_cast<long long>(st.events), static_cast<long long>(st.samples), static_cast<long long>(st.lost),
      static_cast<long long>(st.duplicates), static_cast<long long>(st.out_of_order),
      static_cast<long long>(st.undecodable), static_cast<long long>(st.refused), static_cast<long long>(st.commands),
      seconds, static_cast<double>(st.samples) / std::max(seconds, 1e-9));
  if (writer)
    std::printf("lucid replay: wrote %s (%lld events)\n", out_path.c_str(), static_cast<long long>(writer->events()));
  if (pub) {
    std::printf("lucid replay: republished %lld events at %gx\n", static_cast<long long>(pub->published()), speed);
    for (const auto& [channel, n] : pub->withheld()) {
      std::printf("lucid replay: withheld %lld events on %s (a command type; --allow-commands publishes them)\n",
                  static_cast<long long>(n), channel.c_str());
    }
  }
  const int damage_rc = check_damage("lucid replay", a.input, reader.damage(), a.allow_damaged);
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
  for (const auto& p : t.problems) std::fprintf(stderr, "lucid replay: %s\n", p.c_str());
  if (t.skipped > 0) {
    std::fprintf(stderr, "lucid replay: %s: %zu bad rows skipped in all (%zu of them time outliers)\n", a.input.c_str(),
                 t.skipped, t.outliers);
  }
  std::vector<std::string> notes;
  const auto start = std::chrono::steady_clock::now();
  const CsvTable out = replay_csv(t, config, a.controller, a.input, notes);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (const auto& n : notes) std::printf("lucid replay: %s\n", n.c_str());
  const std::string out_path = a.output.empty() ? beside(a.input, ".replay.csv") : a.output;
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
  app->add_flag("--decode-only", args->decode_only,
                "read and decode the samples, estimate nothing (the I/O baseline of scripts/bench replay)");
  app->add_flag("--controller", args->controller,
                "also run the supervisor and control law (autostart in controller.mode)");
  app->add_flag("--new-only", args->new_only,
                "output (log and republished) only the new channels and the recorded RUN_INFO, "
                "not a copy of every input event");
  app->add_option("--output-prefix", args->output_prefix, "prefix of the new channels")->capture_default_str();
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
