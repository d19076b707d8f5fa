// SPDX-License-Identifier: MIT
// lucid-closed-loop: runs the in-process closed loop (same ticks as the LCM lockstep run) and
// prints its metrics, e.g. to compare controller modes quickly.

#include <CLI/CLI.hpp>
#include <cstdio>

#include "lucid/common/process.hpp"
#include "lucid/config/config.hpp"
#include "lucid/tools/closed_loop.hpp"

int main(int argc, char** argv) {
  return lucid::run_process("lucid-closed-loop", [&] {
    CLI::App app{"lucid-closed-loop: in-process plant + estimator + controller (lockstep semantics), prints metrics."};
    lucid::SystemConfig config;
    lucid::tools::ClosedLoopOptions options;
    app.add_flag("--reuse-covariance", options.reuse_covariance,
                 "the bench estimator takes its covariance from the board's periodic schedule: faster, within 1e-4 N "
                 "of the computed filter (default: computed every tick, equal to the LCM processes)");
    lucid::CliConfig cli_config(app, config, lucid::all_sections());
    lucid::parse_command_line(app, argc, argv);
    cli_config.resolve();
    const auto m = lucid::tools::run_closed_loop(config, {}, options);
    std::printf(
        "mode=%s ticks=%lld rms_f_i_n=%.6g max_abs_f_i_n=%.6g rms_f_h_n=%.6g estimate_rmse_n=%.6g "
        "estimate_max_abs_error_n=%.6g rms_f_r_step_n=%.4g rms_f_fb_force_n=%.4g saturated=%lld safe_stops=%lld\n",
        config.controller.mode.c_str(), static_cast<long long>(m.ticks), m.rms_f_i_n, m.max_abs_f_i_n, m.rms_f_h_n,
        m.estimate_rmse_n, m.estimate_max_abs_error_n, m.rms_f_r_step_n, m.rms_f_fb_force_n,
        static_cast<long long>(m.saturated), static_cast<long long>(m.safe_stops));
    return 0;
  });
}
