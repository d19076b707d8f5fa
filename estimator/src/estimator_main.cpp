// SPDX-License-Identifier: MIT
// lucid-estimator: subscribes SENSOR, runs the configured estimator on every sample and
// publishes one estimate_t per sample on ESTIMATE (lucid::estimator::EstimatorNode), or with
// --estimate-channel on another channel: shadow mode beside an interface board's own estimate.

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "lucid/common/bus.hpp"
#include "lucid/common/process.hpp"
#include "lucid/common/request_auth.hpp"
#include "lucid/config/config.hpp"
#include "lucid/estimator/node/estimator_node.hpp"

int main(int argc, char** argv) {
  return lucid::run_process("lucid-estimator", [&] {
    CLI::App app{
        "lucid-estimator: Kalman filter for the human-robot interaction force.\n"
        "Subscribes SENSOR, publishes ESTIMATE (one estimate_t per sample)."};
    lucid::CommonOptions common;
    lucid::SystemConfig config;
    lucid::Channels channels;
    std::string key_file;
    lucid::add_common_options(app, common);
    lucid::add_key_file_option(app, key_file);
    app.add_option("--estimate-channel", channels.estimate_name,
                   "publish on this channel (after the prefix) instead of ESTIMATE: shadow mode next to an "
                   "interface board's own estimate, for comparison")
        ->check([](const std::string& v) { return v.empty() ? std::string("must not be empty") : std::string(); });
    lucid::CliConfig cli_config(app, config, lucid::all_sections());
    lucid::parse_command_line(app, argc, argv);
    cli_config.resolve();
    lucid::setup_logging("estimator", common.log_level);
    lucid::install_stop_signals();
    const auto key = lucid::load_key(key_file);

    lucid::LcmBus bus(common.lcm_url);
    channels.prefix = common.channel_prefix;
    lucid::estimator::EstimatorNode node(config, bus, channels, key);
    spdlog::info("model {}, K = {} N/m, m_r = {} kg, m_h = {} kg, {} Hz; {} -> {} on {}", config.estimator.model,
                 config.coupling.stiffness_n_per_m, config.robot.mass_kg, config.human.mass_kg, config.loop.rate_hz,
                 channels.sensor(), channels.estimate(), bus.url());
    lucid::log_auth_startup(key, config.controller.require_auth, lucid::key_source(key_file));
    node.run(lucid::stop_requested);
    spdlog::info("stopped: {}", node.summary());
    return 0;
  });
}
