// SPDX-License-Identifier: MIT
// lucid-hw-bridge: the host's end of the interface-board link (lucid::hw_bridge::BridgeNode).
// Opens the board's serial device (or lucid-board-emu's pty), handshakes, configures it and
// publishes its telemetry on SENSOR, ESTIMATE, COMMAND, CONTROLLER_STATUS and BRIDGE_STATUS.

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "lucid/common/bus.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/common/process.hpp"
#include "lucid/common/realtime.hpp"
#include "lucid/common/request_auth.hpp"
#include "lucid/config/config.hpp"
#include "lucid/hw_bridge/node/bridge_node.hpp"

int main(int argc, char** argv) {
  return lucid::run_process("lucid-hw-bridge", [&] {
    CLI::App app{"lucid-hw-bridge: the link to the interface board (a serial device, or lucid-board-emu's pty)."};
    lucid::CommonOptions common;
    lucid::SystemConfig config;
    lucid::hw_bridge::BridgeOptions o;
    std::string summary_path;
    std::string key_file;
    lucid::RealtimeOptions realtime;
    lucid::add_common_options(app, common);
    lucid::add_realtime_options(app, realtime);
    lucid::add_key_file_option(app, key_file);
    app.add_option("--device", o.device, "serial device or pty, e.g. /dev/serial/by-id/usb-...")->required();
    app.add_option("--baud", o.baud, "serial rate (ignored by a pty)")->check(CLI::Range(9600, 4000000));
    app.add_option("--expect-build", o.expect_build, "firmware build id the board must report (0: any)");
    app.add_option("--estimate-channel", o.estimate_channel, "channel of the board's estimate (default ESTIMATE)");
    app.add_flag("!--no-estimate", o.publish_estimate, "do not publish the board's estimate (a host estimator does)");
    app.add_option("--link-timeout", o.link_timeout_s, "board silent this long: reconnect [s]")
        ->check(CLI::Range(0.01, 60.0));
    app.add_flag("--pil", o.pil,
                 "processor in the loop: forward lucid-plant-sim --pil's samples (PIL_SENSOR) to the board and its "
                 "force back (PIL_COMMAND)");
    app.add_option("--capture", o.capture_dir,
                   "write every link byte to DIR/host_to_board.bin and DIR/board_to_host.bin")
        ->check(CLI::ExistingDirectory);
    app.add_option("--summary", summary_path, "write the link statistics as JSON to this file at the end");
    lucid::CliConfig cli_config(app, config, lucid::all_sections());
    lucid::parse_command_line(app, argc, argv);
    cli_config.resolve();
    lucid::setup_logging("hw-bridge", common.log_level);
    lucid::install_stop_signals();
    o.key = lucid::load_key(key_file);
    lucid::log_auth_startup(o.key, config.controller.require_auth, lucid::key_source(key_file));
    spdlog::info("scheduling: {}", lucid::apply_realtime(realtime));  // before the bus: its LCM thread inherits it
    lucid::LcmBus bus(common.lcm_url);
    lucid::hw_bridge::BridgeNode node(config, bus, lucid::Channels{common.channel_prefix}, o);
    node.run(lucid::stop_requested, realtime.busy_poll ? 0 : lucid::hw_bridge::BridgeNode::kMaxWaitUs);
    const std::string summary = node.summary_json();
    spdlog::info("summary:\n{}", summary);
    if (!summary_path.empty()) lucid::write_text_file(summary_path, summary);
    return 0;
  });
}
