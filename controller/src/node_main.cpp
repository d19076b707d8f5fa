// SPDX-License-Identifier: MIT
// lucid-node: lucid-estimator and lucid-controller composed in one process and one thread
// (lucid::controller::ComposedNode), with the scheduling options of a loop process.

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "lucid/common/bus.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/common/process.hpp"
#include "lucid/common/realtime.hpp"
#include "lucid/controller/node/composed_node.hpp"

int main(int argc, char** argv) {
  namespace ctl = lucid::controller;
  return lucid::run_process("lucid-node", [&] {
    CLI::App app{
        "lucid-node: the estimator and the controller in one process (--estimator --controller), the same\n"
        "nodes as lucid-estimator and lucid-controller. Estimates reach the controller without a network hop;\n"
        "every message still goes out on LCM (SENSOR in; ESTIMATE, COMMAND, CONTROLLER_STATUS out)."};
    lucid::CommonOptions common;
    lucid::SystemConfig config;
    lucid::RealtimeOptions realtime;
    ctl::ComposedNode::Parts parts{false, false};
    std::string summary_path;
    lucid::add_common_options(app, common);
    app.add_flag("--estimator", parts.estimator, "run the estimator node");
    app.add_flag("--controller", parts.controller, "run the controller node");
    lucid::add_realtime_options(app, realtime);
    lucid::CliConfig cli_config(app, config, lucid::all_sections());
    app.add_option("--summary", summary_path, "at exit, write the controller's loop statistics as JSON to this file");
    lucid::parse_command_line(app, argc, argv);
    cli_config.resolve();
    lucid::setup_logging("node", common.log_level);
    lucid::install_stop_signals();

    lucid::LcmBus bus(common.lcm_url);
    const lucid::Channels channels{common.channel_prefix};
    ctl::ComposedNode node(config, bus, channels, parts, parts.controller ? ctl::request_bus(common.lcm_url) : nullptr);
    node.start();
    const std::string scheduling = lucid::apply_realtime(realtime);
    spdlog::info("{} on {}; model {}, m_r = {} kg; {}", node.parts_text(), bus.url(), config.estimator.model,
                 config.robot.mass_kg, scheduling);
    node.run(lucid::stop_requested, realtime.busy_poll ? 0 : ctl::ControllerNode::kMaxWaitUs);
    if (ctl::ControllerNode* c = node.controller(); c != nullptr) {
      c->log_summary();
      if (!summary_path.empty()) lucid::write_text_file(summary_path, c->summary_json());  // IoError: exit 3
    }
    if (node.estimator() != nullptr) spdlog::info("estimator: {}", node.estimator()->summary());
    spdlog::info("in process: {} estimates delivered, {} network echoes dropped", bus.delivered_in_process(),
                 bus.own_echoes());
    return 0;
  });
}
