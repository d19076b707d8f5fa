// SPDX-License-Identifier: MIT
// lucid-controller: the supervisor around the transparency law (lucid::controller::ControllerNode).
// Subscribes SENSOR, ESTIMATE and CONTROLLER_REQUEST; publishes COMMAND and CONTROLLER_STATUS.

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "lucid/common/bus.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/common/process.hpp"
#include "lucid/common/request_auth.hpp"
#include "lucid/controller/node/controller_node.hpp"

int main(int argc, char** argv) {
  namespace ctl = lucid::controller;
  return lucid::run_process("lucid-controller", [&] {
    CLI::App app{
        "lucid-controller: supervisor + transparency controller (feedforward + PI acceleration + PD force\n"
        "feedback). Subscribes SENSOR, ESTIMATE and CONTROLLER_REQUEST; publishes COMMAND and\n"
        "CONTROLLER_STATUS. Starts DISABLED (zero force): arm and run with `lucid request`, or set\n"
        "controller.autostart = true (simulation)."};
    lucid::CommonOptions common;
    lucid::SystemConfig config;
    std::string summary_path;
    std::string key_file;
    lucid::add_common_options(app, common);
    lucid::add_key_file_option(app, key_file);
    lucid::CliConfig cli_config(app, config, lucid::all_sections());
    app.add_option("--summary", summary_path, "at exit, write loop statistics as JSON to this file");
    lucid::parse_command_line(app, argc, argv);
    cli_config.resolve();
    lucid::setup_logging("controller", common.log_level);
    lucid::install_stop_signals();
    const auto key = lucid::load_key(key_file);

    lucid::LcmBus bus(common.lcm_url);
    const lucid::Channels channels{common.channel_prefix};
    ctl::RequestIntake intake(config, ctl::request_bus(common.lcm_url), channels.controller_request(), key);
    ctl::ControllerNode node(config, bus, channels, intake);
    intake.start();
    spdlog::info(
        "m_r = {} kg, K_pa = {}, K_ia = {}, K_pf = {}, K_df = {} s, limit {} N, signals from {}; stable in: {}",
        config.robot.mass_kg, config.controller.kp_acc_kg, config.controller.ki_acc_n_s_per_m,
        config.controller.kp_force, config.controller.kd_force_s, config.actuator.force_limit_n,
        config.controller.signal_source, ctl::modes_text(node.stable_modes()));
    if (config.controller.autostart) {
      spdlog::info("autostart: {} as soon as the inputs are healthy", config.controller.mode);
    } else {
      spdlog::info("DISABLED: waiting for requests on {}", channels.controller_request());
    }
    lucid::log_auth_startup(key, config.controller.require_auth, lucid::key_source(key_file));
    node.run(lucid::stop_requested);
    intake.stop();
    node.publish_status();  // after the intake stopped: its counters are final
    node.log_summary();
    if (!summary_path.empty()) lucid::write_text_file(summary_path, node.summary_json());  // IoError: exit 3
    return 0;
  });
}
