// SPDX-License-Identifier: MIT
// lucid simulate: one simulated session of the bench (the in-process closed loop, lockstep
// semantics) written as a recording: what the sensors reported, the load cell included (f_i), in
// the columns `lucid calibrate` and `lucid estimate` read, and the true force (f_i_true). Sessions that differ the way
// real ones do come from the sensors.*_offset_* keys, coupling.stiffness_n_per_m, plant_sim.initial_force_n,
// human_force.* and plant_sim.seed.
#include <cstdio>
#include <memory>
#include <string>

#include "commands.hpp"
#include "lucid/config/config.hpp"
#include "lucid/tools/closed_loop.hpp"
#include "lucid/tools/csv.hpp"

namespace lucid::tools {

namespace {

struct SimulateOptions {
  SystemConfig config;
  std::unique_ptr<CliConfig> cli;
  std::string output;
  int every = 5;
};

int run_simulate(SimulateOptions& o) {
  o.cli->resolve();
  const SystemConfig& c = o.config;
  if (!c.sensors.load_cell_fitted) {
    throw ConfigError("simulate: sensors.load_cell_fitted = false: a recording needs its load cell (f_i column)");
  }
  const bool human = c.sensors.human_sensors_fitted;
  CsvTable t;
  if (human) {
    t.columns = {"t", "x_r", "xd_r", "xdd_r", "f_r", "x_h", "xd_h", "xdd_h", "f_i", "f_i_true"};
  } else {
    t.columns = {"t", "x_r", "xd_r", "xdd_r", "f_r", "f_i", "f_i_true"};
  }
  t.data.assign(t.columns.size(), {});
  std::size_t line = 2;
  const auto m = run_closed_loop(c, [&](const TickRecord& r) {
    if (r.seq % o.every != 0) return;
    const auto& s = r.sensed;
    const double all[] = {r.t_s, s.x_r, s.xd_r, s.xdd_r, s.f_r, s.x_h, s.xd_h, s.xdd_h, s.f_i, r.f_i};
    const double robot_only[] = {r.t_s, s.x_r, s.xd_r, s.xdd_r, s.f_r, s.f_i, r.f_i};
    const double* row = human ? all : robot_only;
    for (std::size_t i = 0; i < t.columns.size(); ++i) t.data[i].push_back(row[i]);
    t.lines.push_back(line++);
  });
  write_csv(o.output, t);
  std::printf(
      "lucid simulate: %zu rows (every %d of %lld ticks at %g Hz), controller %s, RMS f_i %.3f N, RMS f_h %.3f N; "
      "wrote %s\n",
      t.rows(), o.every, static_cast<long long>(m.ticks), c.loop.rate_hz, c.controller.mode.c_str(), m.rms_f_i_n,
      m.rms_f_h_n, o.output.c_str());
  return 0;
}

}  // namespace

Subcommand add_simulate_command(CLI::App& parent) {
  auto o = std::make_shared<SimulateOptions>();
  auto* app = parent.add_subcommand(
      "simulate",
      "one simulated bench session as a CSV recording with its load cell (for lucid calibrate / estimate):\n"
      "another session is another sensors.robot_position_offset_m, human_position_offset_m,\n"
      "robot_force_offset_n, coupling.stiffness_n_per_m, plant_sim.initial_force_n, human_force.*, plant_sim.seed");
  o->cli = std::make_unique<CliConfig>(*app, o->config, all_sections());
  app->add_option("-o,--output", o->output, "CSV to write")->required();
  app->add_option("--every", o->every, "write every N-th loop tick (5: 1 kHz at the default 5 kHz loop)")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  return {app, [o] { return run_simulate(*o); }};
}

}  // namespace lucid::tools
