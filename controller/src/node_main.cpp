// SPDX-License-Identifier: MIT
// lucid-node: lucid-estimator and lucid-controller composed in one process and one thread
// (lucid::controller::ComposedNode), with the scheduling options of a loop process.

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "lucid/common/bus.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/common/process.hpp"
#include "lucid/common/realtime.hpp"
#include "lucid/common/request_auth.hpp"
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
    std::string key_file;
    lucid::add_common_options(app, common);
    lucid::add_key_file_option(app, key_file);
    app.add_flag("--estimator", parts.estimator, "run the estimator node");
    CLI::Option* with_controller = app.add_flag("--controller", parts.controller, "run the controller node");
    lucid::add_realtime_options(app, realtime);
    lucid::CliConfig cli_config(app, config, lucid::all_sections());
    app.add_option("--summary", summary_path, "at exit, write the controller's loop statistics as JSON to this file")
        ->needs(with_controller);
    lucid::parse_command_line(app, argc, argv);
    cli_config.resolve();
    lucid::setup_logging("node", common.log_level);
    lucid::install_stop_signals();
    const auto key = lucid::load_key(key_file);

    // LCM starts a bus's receive thread at its first use: the requests' before the loop turns
    // real-time (it keeps normal scheduling), the loop's bus after (its thread inherits it).
    std::unique_ptr<lucid::Bus> requests = parts.controller ? ctl::request_bus(common.lcm_url) : nullptr;
    if (requests) (void)requests->fileno();
    const std::string scheduling = lucid::apply_realtime(realtime);
    lucid::LcmBus bus(common.lcm_url);
    ctl::ComposedNode node(config, bus, lucid::Channels{common.channel_prefix}, parts, std::move(requests), key);
    node.log_startup(config);
    lucid::log_auth_startup(key, config.controller.require_auth, lucid::key_source(key_file));
    spdlog::info("scheduling: {}", scheduling);
    node.start();  // the intake's thread leaves the loop's CPU and priority (leave_realtime)
    node.run(lucid::stop_requested, realtime.busy_poll ? 0 : ctl::ControllerNode::kMaxWaitUs);
    node.log_summary();
    if (!summary_path.empty()) lucid::write_text_file(summary_path, node.controller()->summary_json());  // exit 3
    return 0;
  });
}
