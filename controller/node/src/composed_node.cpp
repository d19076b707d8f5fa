// SPDX-License-Identifier: MIT
#include "lucid/controller/node/composed_node.hpp"

#include <spdlog/spdlog.h>

#include "lucid/common/config_error.hpp"

namespace lucid::controller {

ComposedNode::ComposedNode(const SystemConfig& config, Bus& bus, const Channels& channels, Parts parts,
                           std::unique_ptr<Bus> request_bus, const std::optional<AuthKey>& key)
    : bus_(bus), channels_(channels) {
  if (!parts.estimator && !parts.controller) {
    throw ConfigError("lucid-node: nothing to run (give --estimator, --controller or both)");
  }
  if (parts.estimator && parts.controller) {
    if (auto* lcm = dynamic_cast<LcmBus*>(&bus); lcm != nullptr) lcm->deliver_in_process(channels.estimate());
  }
  if (parts.controller) {
    if (!request_bus) throw ConfigError("lucid-node: the controller needs a bus for its requests");
    intake_ = std::make_unique<RequestIntake>(config, std::move(request_bus), channels.controller_request(), key);
    controller_ = std::make_unique<ControllerNode>(config, bus, channels, *intake_);
  }
  if (parts.estimator) estimator_ = std::make_unique<estimator::EstimatorNode>(config, bus, channels, key);
}

ComposedNode::~ComposedNode() {
  if (intake_) intake_->stop();
}

void ComposedNode::spin_once(int64_t max_wait_us) {
  if (controller_) {
    controller_->spin_once(max_wait_us);
    if (estimator_) estimator_->report_now();  // the traffic was handled above, for both
  } else {
    estimator_->spin_once(max_wait_us);
  }
}

void ComposedNode::start() {
  if (intake_) intake_->start();
}

void ComposedNode::run(const std::function<bool()>& stop, int64_t max_wait_us) {
  while (!stop()) spin_once(max_wait_us);
  if (intake_) intake_->stop();
  if (controller_) controller_->publish_status();  // after the intake stopped: its counters are final
}

void ComposedNode::log_startup(const SystemConfig& config) const {
  spdlog::info("{} on {}", parts_text(), bus_.url());
  if (estimator_) {
    spdlog::info("estimator: model {}, K = {} N/m, m_r = {} kg, m_h = {} kg, {} Hz; {} -> {}", config.estimator.model,
                 config.coupling.stiffness_n_per_m, config.robot.mass_kg, config.human.mass_kg, config.loop.rate_hz,
                 channels_.sensor(), channels_.estimate());
  }
  if (!controller_) return;
  spdlog::info(
      "controller: m_r = {} kg, K_pa = {}, K_ia = {}, K_pf = {}, K_df = {} s, limit {} N, signals from {}; stable in: "
      "{}",
      config.robot.mass_kg, config.controller.kp_acc_kg, config.controller.ki_acc_n_s_per_m, config.controller.kp_force,
      config.controller.kd_force_s, config.actuator.force_limit_n, config.controller.signal_source,
      modes_text(controller_->stable_modes()));
  if (config.controller.autostart) {
    spdlog::info("autostart: {} as soon as the inputs are healthy", config.controller.mode);
  } else {
    spdlog::info("DISABLED: waiting for requests on {}", channels_.controller_request());
  }
}

void ComposedNode::log_summary() const {
  if (controller_) controller_->log_summary();
  if (estimator_) spdlog::info("estimator: {}", estimator_->summary());
  if (const auto* lcm = dynamic_cast<const LcmBus*>(&bus_); lcm != nullptr && controller_ && estimator_) {
    spdlog::info("in process: {} estimates delivered, {} network echoes dropped, {} forgotten",
                 lcm->delivered_in_process(), lcm->own_echoes(), lcm->echoes_forgotten());
  }
}

std::string ComposedNode::parts_text() const {
  if (controller_ && estimator_) return "estimator + controller";
  return controller_ ? "controller" : "estimator";
}

}  // namespace lucid::controller
