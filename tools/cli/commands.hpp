// SPDX-License-Identifier: MIT
#pragma once
// Subcommands of the `lucid` CLI that live in their own files. Each adds itself to the parent
// app and returns its subcommand and what to run when it was given.

#include <CLI/CLI.hpp>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "lucid/common/process.hpp"
#include "lucid/common/request_auth.hpp"
#include "lucid/tools/csv.hpp"

namespace lucid::tools {

struct Subcommand {
  CLI::App* app;
  std::function<int()> run;
};

/// Prints to stderr how many rows of `path` were skipped, and the first few (nothing when none).
void report_skipped_rows(const std::string& tool, const CsvTable& table, const std::string& path);

/// `lucid params`: every configuration key (the reference, the defaults, the resolved config).
Subcommand add_params_command(CLI::App& parent);

/// `lucid link-budget`: the board link's bytes per second against USART and USB links.
Subcommand add_link_budget_command(CLI::App& parent);

/// `lucid tune`: critically damped gains (thesis eq. 2.8) and stability verdicts.
Subcommand add_tune_command(CLI::App& parent);

/// `lucid request`: sends a controller_request_t and waits for the supervisor's answer.
Subcommand add_request_command(CLI::App& parent);

/// `lucid keygen`: a new key for authenticated requests, in a file of mode 0600.
Subcommand add_keygen_command(CLI::App& parent);

/// `lucid export`: an LCM log to CSV files or a MATLAB .mat file, every field by the schema.
Subcommand add_export_command(CLI::App& parent);

/// `lucid record`: lcm-logger with the run record (run_info_t) as the log's first event.
Subcommand add_record_command(CLI::App& parent, const std::string& command_line);

/// `lucid replay`: a log or CSV through any estimator (and the controller), as fast as possible.
Subcommand add_replay_command(CLI::App& parent, const std::string& command_line);

/// `lucid metrics`: estimation error, transparency, losses, latency (table and JSON).
Subcommand add_metrics_command(CLI::App& parent);

/// `lucid plot`: paper figures through lucid_analysis.plot in the project's Python venv.
Subcommand add_plot_command(CLI::App& parent);

/// `lucid sweep`: the thesis study or any config key over a range, on all cores, resumable.
Subcommand add_sweep_command(CLI::App& parent);

/// `lucid calibrate`: the attachment-agnostic model's robot dynamics and regression from CSVs.
Subcommand add_calibrate_command(CLI::App& parent);

/// `lucid estimate`: the calibrated estimator over a CSV, or any model over an LCM log.
Subcommand add_estimate_command(CLI::App& parent);

/// A session id that stays the same across calls by one user on one host (so `arm` and a later
/// `disarm` come from the same session): LUCID_SESSION if set, else a hash of user@host.
[[nodiscard]] int64_t default_session();

/// `lucid request tare [S]` (request_tare.cpp): asks lucid-estimator for a tare, waits for its end.
/// Exit 0 done, 1 refused or failed, 3 no answer.
int run_tare_request(const CommonOptions& common, int64_t session, const std::string& value, double timeout_s,
                     const std::optional<AuthKey>& key);

/// `lucid simulate`: one simulated session as a CSV recording (simulate_cmd.cpp).
Subcommand add_simulate_command(CLI::App& parent);

}  // namespace lucid::tools
