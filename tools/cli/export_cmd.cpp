// SPDX-License-Identifier: MIT
// `lucid export LOG -o OUT [--format csv|mat]`: every decodable channel of an LCM log, every
// field, to CSV files or a MATLAB file (the writers: lucid/tools/export_writers.hpp).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>
#include <regex>

#include "commands.hpp"
#include "lucid/config/config.hpp"
#include "lucid/tools/decoded_log.hpp"
#include "lucid/tools/export_writers.hpp"

namespace lucid::tools {

namespace {

int run_export(const std::string& log, const std::string& out, const std::string& format, const std::string& prefix,
               const std::string& channel_regex, bool allow_damaged) {
  std::regex keep;
  try {
    keep = std::regex(channel_regex.empty() ? ".*" : channel_regex);
  } catch (const std::regex_error& e) {
    throw ConfigError("export: --channel '" + channel_regex + "' is not a regular expression: " + e.what());
  }
  DecodedLogReader reader(log, prefix);
  DecodedEvent e;
  std::unique_ptr<CsvExport> csv;
  MatExport mat;
  if (format == "csv") csv = std::make_unique<CsvExport>(out);
  int64_t exported = 0;
  while (reader.next(e)) {
    if (!std::regex_match(e.event.channel, keep)) continue;
    ++exported;
    if (csv) {
      csv->add(e);
    } else {
      mat.add(e);
    }
  }
  if (csv) {
    csv->close();
  } else {
    mat.write(out);
  }
  for (const auto& p : reader.problems()) std::fprintf(stderr, "lucid export: %s\n", p.c_str());
  std::printf("lucid export: %s: %lld of %lld events exported to %s (%s)\n", log.c_str(),
              static_cast<long long>(exported), static_cast<long long>(reader.events()), out.c_str(), format.c_str());
  for (const auto& [name, ch] : reader.channels()) {
    std::printf("  %-24s %-28s %8lld events, %lld skipped\n", name.c_str(), ch.type.empty() ? "?" : ch.type.c_str(),
                static_cast<long long>(ch.decoded), static_cast<long long>(ch.skipped));
  }
  const int damage_rc = check_damage("lucid export", log, reader.damage(), allow_damaged);
  if (exported == 0) {
    std::fprintf(stderr, "lucid export: %s: nothing to export\n", log.c_str());
    return 1;
  }
  return damage_rc;
}

}  // namespace

Subcommand add_export_command(CLI::App& parent) {
  auto* app = parent.add_subcommand("export", "LCM log -> CSV files (one per channel) or a MATLAB .mat file");
  struct Args {
    std::string log, out, format = "csv", prefix, channels;
    bool allow_damaged = false;
  };
  auto args = std::make_shared<Args>();
  app->add_option("log", args->log, "LCM log (lcm-logger, lucid record, lucid replay)")
      ->required()
      ->check(CLI::ExistingFile);
  app->add_option("-o,--output", args->out, "csv: a directory (one CHANNEL.csv each); mat: the .mat file")->required();
  app->add_option("--format", args->format, "csv or mat")->check(CLI::IsMember({"csv", "mat"}))->capture_default_str();
  app->add_option("--channel-prefix", args->prefix, "the run's channel prefix (to know SENSOR, ESTIMATE, ...)");
  app->add_option("--channel", args->channels, "only channels matching this regular expression");
  app->add_flag("--allow-damaged", args->allow_damaged, allow_damaged_help());
  return {app, [args] {
            return run_export(args->log, args->out, args->format, args->prefix, args->channels, args->allow_damaged);
          }};
}

}  // namespace lucid::tools
