// SPDX-License-Identifier: MIT
#pragma once
// lucid-node: the estimator and the controller node in one process and one thread, like ROS 2
// components: the same node classes as lucid-estimator and lucid-controller, on one bus. On an
// LcmBus the estimates reach the controller in process (LcmBus::deliver_in_process), so a
// sample is answered one network hop after it was sent instead of two; every message still goes
// out on LCM for loggers, lcm-spy and other hosts. Either node alone is what its own process
// would run. Requests come through a RequestIntake on a bus of its own, as in lucid-controller.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "lucid/common/bus.hpp"
#include "lucid/config/config.hpp"
#include "lucid/controller/node/controller_node.hpp"
#include "lucid/controller/node/request_intake.hpp"
#include "lucid/estimator/node/estimator_node.hpp"

namespace lucid::controller {

class ComposedNode {
 public:
  struct Parts {
    bool estimator = true;
    bool controller = true;
  };

  /// Throws ConfigError when `parts` names neither node. `request_bus` feeds the controller's
  /// intake (unused without the controller; may be null then). `key` authenticates the
  /// requests of both nodes.
  ComposedNode(const SystemConfig& config, Bus& bus, const Channels& channels, Parts parts,
               std::unique_ptr<Bus> request_bus, const std::optional<AuthKey>& key = std::nullopt);
  ComposedNode(const ComposedNode&) = delete;
  ComposedNode& operator=(const ComposedNode&) = delete;
  ~ComposedNode();

  /// One round: the controller's (due answers, requests, timeouts, status, traffic for up to
  /// `max_wait_us`), then the estimator's reports. 0 busy-polls.
  void spin_once(int64_t max_wait_us);
  /// Starts the intake's thread (before the loop thread takes a real-time policy it should
  /// not pass on).
  void start();
  /// Runs until `stop()`, stops the intake and publishes the final status.
  void run(const std::function<bool()>& stop, int64_t max_wait_us);

  /// What runs, with which gains and model, on which URL (lucid-controller's and
  /// lucid-estimator's start-up lines).
  void log_startup(const SystemConfig& config) const;
  /// At exit: the controller's summary, the estimator's counters, the in-process deliveries.
  void log_summary() const;

  [[nodiscard]] ControllerNode* controller() { return controller_.get(); }
  [[nodiscard]] estimator::EstimatorNode* estimator() { return estimator_.get(); }
  /// "estimator + controller", "estimator" or "controller".
  [[nodiscard]] std::string parts_text() const;

 private:
  Bus& bus_;
  Channels channels_;
  std::unique_ptr<RequestIntake> intake_;
  // The controller subscribes first: it holds each sample when the estimator's answer arrives.
  std::unique_ptr<ControllerNode> controller_;
  std::unique_ptr<estimator::EstimatorNode> estimator_;
};

}  // namespace lucid::controller
