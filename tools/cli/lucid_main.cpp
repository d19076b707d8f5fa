// SPDX-License-Identifier: MIT
// lucid: one CLI for recordings, analysis and the controller. Each subcommand lives in its own
// file (tools/cli/*_cmd.cpp) and adds itself here; `lucid SUBCOMMAND --help` lists its options.

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "commands.hpp"
#include "lucid/common/process.hpp"
#include "lucid/config/config.hpp"

int main(int argc, char** argv) {
  return lucid::run_process("lucid", [&] {
    CLI::App app{
        "lucid: record, replay, export, metrics, plot and sweep recordings; calibrate and estimate; list the "
        "parameters; "
        "tune and request the controller."};
    app.require_subcommand(1);
    namespace t = lucid::tools;
    std::string command_line;  // for the run records of record and replay
    for (int i = 0; i < argc; ++i) command_line += (i > 0 ? " " : "") + std::string(argv[i]);
    const std::vector<t::Subcommand> commands = {
        t::add_record_command(app, command_line),
        t::add_replay_command(app, command_line),
        t::add_export_command(app),
        t::add_metrics_command(app),
        t::add_plot_command(app),
        t::add_sweep_command(app),
        t::add_calibrate_command(app),
        t::add_estimate_command(app),
        t::add_simulate_command(app),
        t::add_params_command(app),
        t::add_link_budget_command(app),
        t::add_tune_command(app),
        t::add_request_command(app),
        t::add_keygen_command(app),
    };
    if (argc > 1 && argv[1][0] != '-') {  // CLI11 would only say "a subcommand is required"
      std::string names;
      bool known = false;
      for (const auto& c : commands) {
        names += (names.empty() ? "" : ", ") + c.app->get_name();
        known = known || c.app->get_name() == argv[1];
      }
      if (!known)
        throw lucid::ConfigError(std::string("unknown subcommand '") + argv[1] + "' (allowed: " + names + ")");
    }
    lucid::parse_command_line(app, argc, argv);
    for (const auto& c : commands) {
      if (c.app->parsed()) return c.run();
    }
    return 2;  // unreachable: CLI11 requires one subcommand
  });
}
