// SPDX-License-Identifier: MIT
// `lucid estimate FILE --calibration CAL.toml... -o OUT.csv`: offline estimation.
//  - a CSV (columns by header name; IC2D names accepted): the calibrated attachment-agnostic
//    estimator (lucid::analysis::run_agnostic), faster than real time; OUT.csv keeps every input
//    column and adds f_i_est, var_f_i;
//  - an LCM log: the configured estimator (any model) over its SENSOR events
//    (lucid::tools::estimate_log); OUT.csv holds the samples, the estimate and the truth.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>

#include "commands.hpp"
#include "lucid/analysis/calibration.hpp"
#include "lucid/config/config.hpp"
#include "lucid/tools/csv.hpp"
#include "lucid/tools/estimate_log.hpp"
#include "lucid/tools/lcm_log.hpp"

namespace lucid::tools {

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

SystemConfig load_config(const std::vector<std::string>& files) {
  SystemConfig c;
  ConfigSchema schema(c);
  std::ifstream probe(default_config_path());
  if (probe) schema.apply_file(default_config_path());
  for (const auto& f : files) schema.apply_file(f);
  if (c.estimator.model == "agnostic") c.controller.signal_source = "sensor";  // offline: no controller
  validate(c);
  return c;
}

int run_estimate_log(const std::string& path, const SystemConfig& c, const std::string& out_path,
                     const std::string& prefix, bool allow_damaged) {
  const auto start = std::chrono::steady_clock::now();
  const LogEstimate r = estimate_log(path, c, prefix);
  const double seconds = seconds_since(start);
  write_csv(out_path, r.table);
  for (const auto& p : r.problems) std::fprintf(stderr, "lucid estimate: %s: %s\n", path.c_str(), p.c_str());
  if (r.undecodable > kListedUndecodable) {
    std::fprintf(stderr, "lucid estimate: %lld undecodable SENSOR events in all\n",
                 static_cast<long long>(r.undecodable));
  }
  std::string others;
  for (const auto& [ch, n] : r.other_channels) others += " " + ch + "(" + std::to_string(n) + ")";
  std::printf(
      "lucid estimate: %s: %zu samples (%lld lost, %lld duplicates), model %s, %.0f samples/s; other "
      "channels:%s; wrote %s\n",
      path.c_str(), r.table.rows(), static_cast<long long>(r.lost), static_cast<long long>(r.duplicates),
      c.estimator.model.c_str(), static_cast<double>(r.table.rows()) / std::max(seconds, 1e-9),
      others.empty() ? " none" : others.c_str(), out_path.c_str());
  return check_damage("lucid estimate", path, r.damage, allow_damaged);
}

int estimate(const std::string& path, const std::vector<std::string>& calibration_files, const std::string& out_path,
             const std::string& prefix, bool allow_damaged, double tare_s, bool no_offset_tracking) {
  SystemConfig c = load_config(calibration_files);
  if (no_offset_tracking) c.calibration.offset_tracking = false;
  if (is_lcm_log(path)) {
    if (tare_s > 0.0) {
      throw ConfigError("estimate --tare: " + path +
                        " is an LCM log; a tare runs on CSV recordings (live: lucid request tare)");
    }
    return run_estimate_log(path, c, out_path, prefix, allow_damaged);
  }
  if (c.estimator.model != "agnostic") {
    throw ConfigError("estimate: estimator.model = \"" + c.estimator.model +
                      "\": offline estimation runs the calibrated \"agnostic\" model (write one with lucid calibrate)");
  }
  CsvTable t = read_csv(path);
  report_skipped_rows("lucid", t, path);
  const auto start = std::chrono::steady_clock::now();
  analysis::AgnosticRun r = analysis::run_agnostic(t, c, path, tare_s);
  const double seconds = seconds_since(start);
  t.columns.emplace_back("f_i_est");
  t.data.push_back(std::move(r.f_i_est));
  t.columns.emplace_back("var_f_i");
  t.data.push_back(std::move(r.var_f_i));
  write_csv(out_path, t);
  std::printf(
      "lucid estimate: %zu rows (dt %.6g s), %zu with rejected values, %.0f rows/s (%.0fx real time); wrote %s\n",
      t.rows(), r.dt_s, r.rejected, static_cast<double>(t.rows()) / seconds,
      static_cast<double>(t.rows()) * r.dt_s / seconds, out_path.c_str());
  if (tare_s > 0.0) {
    std::printf(
        "lucid estimate: tare over the first %.3g s (rows 0..%zu at rest): the estimate moved by %+.3f N from row %zu "
        "on (rest reference %.3f N); its offset std is now %.2f N instead of %.2f N\n",
        tare_s, r.tare_end_row, r.tare_correction_n, r.tare_end_row, c.calibration.rest_force_n,
        c.calibration.tare_offset_std_n, c.calibration.session_offset_std_n);
  }
  if (c.calibration.offset_tracking) {
    std::printf(
        "lucid estimate: offset tracking (towards the calibration's mean f_i %.3f N, forgetting after %.0f s): "
        "%+.3f N taken off the estimate at the end, from %.1f s of it\n",
        c.calibration.interaction_mean_n, c.calibration.offset_forget_s, r.tracked_offset_n, r.tracked_weight_s);
  }
  return 0;
}

}  // namespace

Subcommand add_estimate_command(CLI::App& parent) {
  struct Args {
    std::string file, out, prefix;
    std::vector<std::string> calibration;
    bool allow_damaged = false;
    double tare_s = 0.0;
    bool no_offset_tracking = false;
  };
  auto a = std::make_shared<Args>();
  auto* est = parent.add_subcommand("estimate", "run the calibrated estimator over a CSV recording");
  est->add_option("--channel-prefix", a->prefix, "LCM log: the channel prefix of the run");
  est->add_option("file", a->file,
                  "CSV recording (t, x_r, xd_r|v_r, xdd_r|a_r, f_r), or an LCM log (its SENSOR events; any "
                  "estimator.model of the --calibration/config files)")
      ->required()
      ->check(CLI::ExistingFile);
  est->add_option("--calibration", a->calibration,
                  "calibration TOML(s) from lucid calibrate, or config TOML(s) for a log (regular files)")
      ->required();
  est->add_option("-o,--output", a->out, "CSV to write (inputs + f_i_est, var_f_i)")->required();
  est->add_flag("--allow-damaged", a->allow_damaged, "LCM log: " + allow_damaged_help());
  est->add_option("--tare", a->tare_s,
                  "CSV: tare the force offset over the first S seconds, robot and human at rest (the estimate then "
                  "reads the calibration's rest force there) [s]")
      ->check(CLI::Range(0.1, 3600.0));
  est->add_flag("--no-offset-tracking", a->no_offset_tracking,
                "do not track this session's force offset (calibration.offset_tracking = false): the "
                "calibration's offset holds");
  return {est, [a] {
            return estimate(a->file, a->calibration, a->out, a->prefix, a->allow_damaged, a->tare_s,
                            a->no_offset_tracking);
          }};
}

}  // namespace lucid::tools
