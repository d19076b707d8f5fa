// SPDX-License-Identifier: MIT
// lucid-plant-sim: the simulated bench (lucid::plant_sim::PlantNode). Publishes SENSOR and
// SIM_TRUTH every tick and applies COMMAND, in real time or in lockstep with the loop; prints
// (and with --summary writes as JSON) ground-truth metrics at the end.

#include <spdlog/spdlog.h>
#include <sys/prctl.h>
#include <CLI/CLI.hpp>

#include "lucid/common/bus.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/common/process.hpp"
#include "lucid/config/config.hpp"
#include "lucid/plant_sim/node/plant_node.hpp"

int main(int argc, char** argv) {
  return lucid::run_process("lucid-plant-sim", [&] {
    CLI::App app{
        "lucid-plant-sim: simulated two-mass bench (plant, human force, sensors, actuator).\n"
        "Publishes SENSOR and SIM_TRUTH, applies COMMAND."};
    lucid::CommonOptions common;
    lucid::SystemConfig config;
    std::string summary_path;
    bool pil = false;
    lucid::add_common_options(app, common);
    app.add_flag("--pil", pil,
                 "processor in the loop: publish the samples on PIL_SENSOR and take commands from PIL_COMMAND "
                 "(lucid-hw-bridge --pil runs them through the board)");
    lucid::CliConfig cli_config(app, config, lucid::all_sections());
    app.add_option("--clock", config.plant_sim.clock, "shorthand for --plant_sim.clock")
        ->check(CLI::IsMember({"realtime", "lockstep"}));
    app.add_option("--duration", config.plant_sim.duration_s, "shorthand for --plant_sim.duration_s [s]")
        ->check(CLI::Range(0.0, 1e7));
    app.add_option("--seed", config.plant_sim.seed, "shorthand for --plant_sim.seed")->check(CLI::NonNegativeNumber);
    app.add_option("--summary", summary_path, "write the run's ground-truth metrics as JSON to this file");
    lucid::parse_command_line(app, argc, argv);
    // Shorthands were stored into config before the files were read: re-apply them on top.
    const auto clock = config.plant_sim.clock;
    const auto duration = config.plant_sim.duration_s;
    const auto seed = config.plant_sim.seed;
    cli_config.resolve();
    if (app.count("--clock")) config.plant_sim.clock = clock;
    if (app.count("--duration")) config.plant_sim.duration_s = duration;
    if (app.count("--seed")) config.plant_sim.seed = seed;
    lucid::validate(config);
    lucid::setup_logging("plant-sim", common.log_level);
    lucid::install_stop_signals();
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);  // 1 us timer slack: 5 kHz needs tight wake-ups

    lucid::LcmBus bus(common.lcm_url);
    const lucid::Channels channels{common.channel_prefix};
    lucid::plant_sim::PlantNode node(config, bus, channels, pil);
    const int rc = node.run(lucid::stop_requested);
    const std::string summary = node.summary_json();
    spdlog::info("summary:\n{}", summary);
    if (!summary_path.empty()) lucid::write_text_file(summary_path, summary);  // IoError: exit 3
    return rc;
  });
}
