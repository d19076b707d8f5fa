// SPDX-License-Identifier: MIT
// `lucid calibrate FILE... -o CAL.toml [--train-fraction F] [--strap] [--no-regression]`: fits
// the attachment-agnostic model's robot dynamics (effective mass, viscous and Coulomb
// friction, force offset), optionally a strap and the regression pseudo-measurement, from
// recordings with a load cell (lucid::analysis::calibrate_agnostic); reports the fits and
// writes a TOML fragment that `lucid estimate` (and --config) loads.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "lucid/analysis/calibration.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/common/process.hpp"
#include "lucid/tools/csv.hpp"

namespace lucid::tools {

namespace {

void print_dynamics(const std::vector<analysis::FileDynamicsFit>& files, const analysis::LinearFit& j) {
  for (const auto& f : files) {
    const auto& c = f.fit.coef;
    std::printf("  %-40s %7zu rows: m %7.3f kg  b %8.2f N*s/m  F_c %6.2f N  f_0 %7.2f N  residual %.3f N\n",
                f.path.c_str(), f.rows, c(0), c(1), c(2), c(3), f.fit.residual_rms);
  }
  std::printf("  joint fit over %zu rows: m %.4f kg, b %.3f N*s/m, F_c %.3f N, f_0 %.3f N; residual %.3f N, R^2 %.4f\n",
              j.samples, j.coef(0), j.coef(1), j.coef(2), j.coef(3), j.residual_rms, j.r_squared);
  if (files.size() > 1) {
    std::printf(
        "  note: force offsets usually differ between runs; per-file calibration (one file) fits each run's own\n");
  }
}

void print_rest(const analysis::Calibration& cal) {
  if (cal.strap) {
    const auto& s = *cal.strap;
    std::printf("  strap fit: K %.1f N/m, c %.2f N*s/m, offset %.2f N; residual %.3f N, R^2 %.4f\n", s.coef(0),
                s.coef(1), s.coef(2), s.residual_rms, s.r_squared);
  }
  if (cal.regression) {
    const auto& r = *cal.regression;
    std::printf(
        "  regression of f_i on %zu terms: residual %.3f N, R^2 %.4f; fitted on all files but one, on that "
        "one: %.3f N\n",
        r.terms, r.fit.residual_rms, r.fit.r_squared, r.across_files_rmse_n);
    std::printf("    %-12s %16s %18s  (RMSE growth without the term, N)\n", "term", "in the files", "across files");
    for (const auto& c : r.contributions) {
      std::printf("    %-12s %16.3f %18.3f%s\n", c.name.c_str(), c.in_sample_n, c.across_files_n,
                  c.does_not_carry_over() ? "  WARNING: helps in the files, hurts across them" : "");
    }
    for (const auto& c : r.contributions) {
      if (c.does_not_carry_over()) {
        std::fprintf(stderr,
                     "lucid calibrate: warning: regression term '%s' lowers the error in the files by %.3f N but "
                     "raises it by %.3f N on a file it was not fitted on: it will not carry over to another session "
                     "(leave it out with --terms)\n",
                     c.name.c_str(), c.in_sample_n, -c.across_files_n);
      }
    }
  }
  const analysis::SessionReport sessions = analysis::session_report(cal);
  std::fputs(sessions.text.c_str(), stdout);
  if (!sessions.warning.empty()) std::fprintf(stderr, "lucid calibrate: warning: %s\n", sessions.warning.c_str());
  std::printf("  output lead (robot signals behind the force), RMSE on the training rows:");
  for (std::size_t step = 0; step < cal.lead_rmse_n.size(); ++step)
    std::printf(" %zu:%.3f", step, cal.lead_rmse_n[step]);
  std::printf("\n  chosen output lead %.4f s\n", cal.params.output_lead_s);
}

int calibrate(const std::vector<std::string>& files, const std::string& out_path,
              const analysis::CalibrationOptions& o) {
  std::vector<CsvTable> tables;
  for (const auto& f : files) {
    tables.push_back(read_csv(f));
    report_skipped_rows("lucid", tables.back(), f);
  }
  analysis::CalibrationOptions options = o;
  options.on_dynamics_fit = [&o](const auto& per_file, const auto& joint) {
    std::printf("lucid calibrate: attachment-agnostic model, first %.0f %% of each file\n", 100 * o.train_fraction);
    print_dynamics(per_file, joint);
  };
  const analysis::Calibration cal = analysis::calibrate_agnostic(tables, files, options);
  print_rest(cal);
  write_text_file(out_path, analysis::calibration_toml(cal.params, files, o.train_fraction, utc_time_text()));
  std::printf("  wrote %s\n", out_path.c_str());
  return 0;
}

}  // namespace

Subcommand add_calibrate_command(CLI::App& parent) {
  struct Args {
    std::vector<std::string> files;
    std::string out;
    analysis::CalibrationOptions options;
    bool no_regression = false;
    bool no_offset_tracking = false;
  };
  auto a = std::make_shared<Args>();
  auto* cal = parent.add_subcommand("calibrate", "fit the robot dynamics from recordings with a load cell (f_i/f_int)");
  cal->add_option("files", a->files, "CSV recordings (t, x_r, xd_r|v_r, xdd_r|a_r, f_r, f_i|f_int)")
      ->required()
      ->check(CLI::ExistingFile);
  cal->add_option("-o,--output", a->out, "calibration TOML to write")->required();
  cal->add_option("--train-fraction", a->options.train_fraction, "fit on the first fraction of each file's rows")
      ->check(CLI::Range(0.01, 1.0))
      ->capture_default_str();
  cal->add_option("--coulomb-velocity", a->options.coulomb_velocity_m_per_s, "v_c of tanh(xd_r / v_c) [m/s]")
      ->check(CLI::Range(1e-5, 1.0))
      ->capture_default_str();
  cal->add_flag("--strap", a->options.strap,
                "also fit a linear strap (needs x_h, xd_h|v_h) and use it as a pseudo-measurement");
  cal->add_flag("--no-regression", a->no_regression,
                "do not fit the regression of f_i on the measured signals (robot dynamics only)");
  cal->add_flag("--no-offset-tracking", a->no_offset_tracking,
                "do not track a session's force offset against the files' mean f_i (calibration.offset_tracking)");
  cal->add_option("--terms", a->options.regression_terms,
                  "the regression's terms, comma separated, from: f_r, xdd_r, xd_r, coulomb, one, p, p2, p3, xd_h, "
                  "xdd_h, deflection (default: f_r, xdd_r, xd_r, coulomb, one and, when every file has them, xd_h, "
                  "xdd_h: the terms that carry over to another session)")
      ->delimiter(',');
  return {cal, [a] {
            a->options.regression = !a->no_regression;
            a->options.offset_tracking = !a->no_offset_tracking;
            return calibrate(a->files, a->out, a->options);
          }};
}

}  // namespace lucid::tools
