// SPDX-License-Identifier: MIT
#include "lucid/controller/node/composed_node.hpp"

#include "lucid/common/config_error.hpp"

namespace lucid::controller {

ComposedNode::ComposedNode(const SystemConfig& config, Bus& bus, const Channels& channels, Parts parts,
                           std::unique_ptr<Bus> request_bus) {
  if (!parts.estimator && !parts.controller) {
    throw ConfigError("lucid-node: nothing to run (give --estimator, --controller or both)");
  }
  if (parts.estimator && parts.controller) {
    if (auto* lcm = dynamic_cast<LcmBus*>(&bus); lcm != nullptr) lcm->deliver_in_process(channels.estimate());
  }
  if (parts.controller) {
    if (!request_bus) throw ConfigError("lucid-node: the controller needs a bus for its requests");
    intake_ = std::make_unique<RequestIntake>(config, std::move(request_bus), channels.controller_request());
    controller_ = std::make_unique<ControllerNode>(config, bus, channels, *intake_);
  }
  if (parts.estimator) estimator_ = std::make_unique<estimator::EstimatorNode>(config, bus, channels);
}

ComposedNode::~ComposedNode() {
  if (intake_) intake_->stop();
}

void ComposedNode::spin_once(int64_t max_wait_us) {
  if (controller_) {
    controller_->spin_once(max_wait_us);
    if (estimator_) estimator_->spin_once(0);  // its reports; the traffic was handled above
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

std::string ComposedNode::parts_text() const {
  if (controller_ && estimator_) return "estimator + controller";
  return controller_ ? "controller" : "estimator";
}

}  // namespace lucid::controller
