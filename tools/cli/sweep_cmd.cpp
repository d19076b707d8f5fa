// SPDX-License-Identifier: MIT
// `lucid sweep`: parameter studies in-process on all cores, resumable, with a progress bar.
//   lucid sweep --study thesis            the thesis's estimator study (§3.2.1, Fig. 3.28):
//                                         every condition x every model, open loop; ends
//                                         with `RESULT sensitivity` (scripts/bench sensitivity)
//   lucid sweep --study transparency      transparency ratio per condition and controller mode,
//                                         averaged over --seeds; prints a table and ends with
//                                         `RESULT transparency` (scripts/bench transparency)
//   lucid sweep --param KEY=V1,V2,...     any config key over values (or KEY=START:STOP:N);
//              [--param KEY2=...]         several --param: the full grid; each case runs the
//                                         closed loop controlled and passive (same seed)
// Writes DIR/sweep.csv (one row per case, appended as each finishes: rerun the same command to
// resume), DIR/sweep.md and DIR/sweep.png (lucid plot). Config options set the base of every
// case (--plant_sim.duration_s 5, --config FILE, ...).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/common/process.hpp"
#include "lucid/config/config.hpp"
#include "lucid/tools/closed_loop.hpp"
#include "lucid/tools/parallel.hpp"
#include "lucid/tools/sensitivity.hpp"
#include "lucid/tools/studies.hpp"
#include "lucid/tools/sweep.hpp"
#include "lucid/tools/sweep_specs.hpp"

namespace lucid::tools {

namespace {

struct SweepArgs {
  std::string study, out;
  std::vector<std::string> params;
  unsigned jobs = default_threads();
  bool fresh = false, no_plot = false;
  double score_from_s = 1.0;
  double linear_over = 20.0, robust_under = 5.0;  ///< thesis study goal, %
  int seeds = 3;                                  ///< transparency study
  double goal = 0.03;                             ///< transparency study: full controller, bench condition
};

int run_sweep_command(const SweepArgs& a, const SystemConfig& base) {
  if (a.study.empty() == a.params.empty()) {
    throw ConfigError("sweep: give either --study thesis|transparency or --param KEY=...");
  }
  if (a.study == "transparency") return transparency_study(base, a.seeds, a.goal, a.jobs);
  const SweepSpec spec = a.study.empty() ? param_spec(base, a.params) : thesis_spec(base, a.score_from_s);
  const std::string dir = a.out.empty() ? "runs/sweep-" + local_time_stamp() : a.out;
  claim_sweep_dir(dir, spec, a.fresh);
  const std::string csv = dir + "/sweep.csv";
  const SweepOutcome out = run_sweep(spec, csv, a.jobs, a.fresh, stderr_progress_bar("lucid sweep"));
  write_text_file(dir + "/sweep.md", sweep_markdown(spec, out));
  std::printf("lucid sweep: %zu cases (%zu resumed from %s, %zu run now on %u threads)\n", spec.cases.size(),
              out.resumed, csv.c_str(), out.ran, a.jobs);
  std::printf("%s", sweep_markdown(spec, out).c_str());
  for (const auto& f : out.failures) std::fprintf(stderr, "lucid sweep: failed: %s\n", f.c_str());
  std::printf("lucid sweep: wrote %s, %s/sweep.md\n", csv.c_str(), dir.c_str());
  if (!a.no_plot && out.failures.empty()) {
    std::vector<std::string> args = {"/proc/self/exe", "plot"};
    if (a.study.empty()) {
      args.insert(args.end(), {"sweep", csv, "--x", spec.label_columns[0], "--y", "transparency_ratio"});
      if (spec.label_columns.size() > 1) args.insert(args.end(), {"--series", spec.label_columns[1]});
    } else {
      args.insert(args.end(), {"sensitivity", csv});
    }
    args.insert(args.end(), {"-o", dir + "/sweep.png"});
    if (run_child(args) != 0) std::fprintf(stderr, "lucid sweep: the plot failed (lucid plot)\n");
  }
  // Last: its RESULT line ends the output (scripts/bench).
  if (!a.study.empty() && out.failures.empty()) {
    sensitivity_report(base, thesis_results(spec, out), a.linear_over, a.robust_under, a.score_from_s);
  }
  return out.failures.empty() ? 0 : 1;
}

}  // namespace

Subcommand add_sweep_command(CLI::App& parent) {
  auto* app = parent.add_subcommand("sweep", "parameter studies on all cores: the thesis study or any config key");
  auto args = std::make_shared<SweepArgs>();
  auto config = std::make_shared<SystemConfig>();
  auto cli = std::make_shared<CliConfig>(*app, *config, all_sections());
  app->add_option("--study", args->study, "a predefined study")->check(CLI::IsMember({"thesis", "transparency"}));
  app->add_option("--param", args->params, "KEY=V1,V2,... or KEY=START:STOP:N (repeat: a grid)");
  app->add_option("-o,--output", args->out, "directory (default runs/sweep-DATE); the same one resumes");
  app->add_option("--jobs", args->jobs, "parallel runs")->check(CLI::Range(1U, 256U))->capture_default_str();
  app->add_flag("--fresh", args->fresh, "discard the cases already in the directory");
  app->add_flag("--no-plot", args->no_plot, "write no sweep.png");
  app->add_option("--score-from", args->score_from_s, "thesis study: score from this time, s")->capture_default_str();
  app->add_option("--linear-over", args->linear_over, "thesis study goal: where a linear filter exceeds this %...")
      ->capture_default_str();
  app->add_option("--robust-under", args->robust_under, "... every robust model stays under this %")
      ->capture_default_str();
  app->add_option("--seeds", args->seeds, "transparency study: average over seeds 1..N")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app->add_option("--goal", args->goal, "transparency study: goal for the full controller on the bench condition")
      ->capture_default_str();
  return {app, [args, config, cli] {
            cli->resolve();
            return run_sweep_command(*args, *config);
          }};
}

}  // namespace lucid::tools
