// SPDX-License-Identifier: MIT
// `lucid metrics LOG|CSV`: the numbers of a run (lucid::analysis::log_metrics, csv_metrics:
// estimation error, transparency, sequence losses, latency and deadline misses), as a table and
// as JSON (flat keys, units in the names) for scripts.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "lucid/analysis/log_metrics.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/tools/csv.hpp"
#include "lucid/tools/lcm_log.hpp"

namespace lucid::tools {

namespace {

struct MetricsArgs {
  std::string input, passive, json, prefix, estimate_channel = "ESTIMATE";
  analysis::MetricsOptions options;
  bool allow_damaged = false;
};

/// Reads a log and prints its problems; `rc` takes the damage verdict.
analysis::RunLog read_checked(const std::string& path, const MetricsArgs& a, int& rc) {
  analysis::RunLog d = analysis::read_run_log(path, a.prefix, a.estimate_channel);
  for (const auto& p : d.problems) std::fprintf(stderr, "lucid metrics: %s\n", p.c_str());
  rc = std::max(rc, check_damage("lucid metrics", path, d.damage, a.allow_damaged));
  return d;
}

int metrics_log(const MetricsArgs& a, analysis::MetricsReport& rep) {
  int rc = 0;
  const analysis::RunLog d = read_checked(a.input, a, rc);
  // The passive run only scores the transparency, which needs the controlled run's truth.
  const bool use_passive = !a.passive.empty() && d.sim_truth;
  analysis::RunLog passive;
  if (use_passive) passive = read_checked(a.passive, a, rc);
  if (!analysis::log_metrics(d, use_passive ? &passive : nullptr, a.options, rep)) {
    std::fprintf(stderr, "lucid metrics: %s: no estimate with a truth, no SIM_TRUTH and no commands\n",
                 a.input.c_str());
    return 1;
  }
  return rc;
}

int metrics_csv(const MetricsArgs& a, analysis::MetricsReport& rep) {
  const CsvTable t = read_csv(a.input);
  for (const auto& p : t.problems) std::fprintf(stderr, "lucid metrics: %s\n", p.c_str());
  return analysis::csv_metrics(t, a.input, a.options.from_s, rep) ? 0 : 1;
}

}  // namespace

Subcommand add_metrics_command(CLI::App& parent) {
  auto* app = parent.add_subcommand("metrics", "estimation error, transparency, losses and latency of a log or CSV");
  auto a = std::make_shared<MetricsArgs>();
  app->add_option("input", a->input, "LCM log, or CSV with t, f_i_est and f_i_true|f_i|f_int")
      ->required()
      ->check(CLI::ExistingFile);
  app->add_option("--passive", a->passive, "the same run with the robot passive: transparency ratio")
      ->check(CLI::ExistingFile);
  app->add_flag("--allow-damaged", a->allow_damaged, allow_damaged_help());
  app->add_option("--json", a->json, "also write the metrics as JSON to this file ('-': stdout only JSON)");
  app->add_option("--channel-prefix", a->prefix, "the run's channel prefix");
  app->add_option("--estimate-channel", a->estimate_channel, "estimate channel to score (e.g. REPLAY_ESTIMATE)")
      ->capture_default_str();
  app->add_option("--from-s", a->options.from_s,
                  "score from this time after the first sample, s (the controller ramp-in)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app->add_option("--period-us", a->options.period_us, "deadline, us (default: the recorded loop period, else 200)")
      ->check(CLI::PositiveNumber);
  return {app, [a] {
            analysis::MetricsReport rep;
            const int rc = is_lcm_log(a->input) ? metrics_log(*a, rep) : metrics_csv(*a, rep);
            if (a->json == "-") {
              std::printf("%s", rep.json().c_str());
            } else {
              std::printf("lucid metrics:\n");
              for (const auto& [key, value] : rep.rows()) std::printf("  %-34s %s\n", key.c_str(), value.c_str());
              if (!a->json.empty()) write_text_file(a->json, rep.json());
            }
            return rc;
          }};
}

}  // namespace lucid::tools
