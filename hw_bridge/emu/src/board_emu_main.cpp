// SPDX-License-Identifier: MIT
// lucid-board-emu: the interface board's loop around the simulated bench, behind a pty
// (lucid::hw_bridge::BoardEmu). lucid-hw-bridge --device LINK talks to it as to a real board.
// Faults on request, for scripts/bench faults: SIGUSR1 pulls the cable for --pull-for seconds,
// SIGUSR2 resets the board (its loop starts again unconfigured, the bench goes on).

#include <spdlog/spdlog.h>
#include <sys/prctl.h>
#include <CLI/CLI.hpp>

#include "lucid/common/bus.hpp"
#include "lucid/common/config_error.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/common/process.hpp"
#include "lucid/common/realtime.hpp"
#include "lucid/config/config.hpp"
#include "lucid/hw_bridge/emu/board_emu.hpp"

int main(int argc, char** argv) {
  return lucid::run_process("lucid-board-emu", [&] {
    CLI::App app{"lucid-board-emu: an emulated interface board (its loop, a simulated bench) behind a pty."};
    lucid::CommonOptions common;
    lucid::SystemConfig config;
    lucid::hw_bridge::EmuOptions o;
    std::string summary_path;
    double pull_for_s = 0.2;
    lucid::RealtimeOptions realtime;  // the bench's board has a CPU of its own; this one shares the host's
    lucid::add_common_options(app, common);
    lucid::add_realtime_options(app, realtime);
    app.add_option("--link", o.link_path, "make this symlink to the pty (the bridge's --device)")->required();
    app.add_option("--build-id", o.firmware_build, "firmware build id the board reports");
    app.add_option("--unplug-at", o.unplug_at_s, "pull the cable at this simulated time [s]");
    app.add_option("--unplug-for", o.unplug_for_s, "... for this long [s]")->check(CLI::Range(0.0, 60.0));
    app.add_option("--reset-at", o.reset_at_s, "reset the board at this simulated time [s]");
    app.add_option("--pull-for", pull_for_s, "a cable pull on SIGUSR1 lasts this long [s]")
        ->check(CLI::Range(0.0, 60.0));
    app.add_option("--summary", summary_path, "write the run's ground-truth metrics as JSON to this file");
    lucid::CliConfig cli_config(app, config, lucid::all_sections());
    lucid::parse_command_line(app, argc, argv);
    cli_config.resolve();
    lucid::validate(config);
    if (realtime.busy_poll)
      throw lucid::ConfigError("--busy-poll: lucid-board-emu sleeps to its 5 kHz schedule, it polls no bus");
    lucid::setup_logging("board-emu", common.log_level);
    lucid::install_stop_signals();
    lucid::hw_bridge::install_fault_signals(pull_for_s);
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);  // 1 us timer slack: 5 kHz needs tight wake-ups
    spdlog::info("scheduling: {}", lucid::apply_realtime(realtime));

    lucid::LcmBus bus(common.lcm_url);
    const lucid::Channels channels{common.channel_prefix};
    lucid::hw_bridge::BoardEmu emu(config, bus, channels, o);
    emu.run(lucid::stop_requested);
    const std::string summary = emu.summary_json();
    spdlog::info("summary:\n{}", summary);
    if (!summary_path.empty()) lucid::write_text_file(summary_path, summary);
    return 0;
  });
}
