// SPDX-License-Identifier: MIT
#pragma once
// The controller's input for one tick of the in-process closed loop, from that tick's
// measurement and estimate, exactly as run_closed_loop builds it. Shared with the cost
// breakdown of scripts/bench sim-speed, which times the loop's parts on their recorded inputs.

#include <cstdint>

#include "lucid/config/config.hpp"
#include "lucid/controller/supervisor.hpp"
#include "lucid/estimator/any_estimator.hpp"
#include "lucid/plant_sim/sensor_model.hpp"

namespace lucid::tools {

struct ControlInputOptions {
  bool estimate_signals = true;        ///< controller.signal_source = "estimate"
  int64_t max_estimate_age_ticks = 0;  ///< controller.max_estimate_age_ticks
};

[[nodiscard]] inline ControlInputOptions control_input_options(const SystemConfig& c) {
  return {c.controller.signal_source == "estimate", c.controller.max_estimate_age_ticks};
}

/// The supervisor's input from the sensors and the estimate of the same tick (age 0: in-process
/// lockstep).
[[nodiscard]] inline controller::TickInput<double> control_input(const ControlInputOptions& o,
                                                                 const plant_sim::Measured& meas,
                                                                 const estimator::AnyOutput& e) {
  constexpr uint32_t kHumanAndRobotSignals =
      sensor_bit::kXddH | sensor_bit::kXddR | sensor_bit::kXdH | sensor_bit::kXdR;
  controller::TickInput<double> in{};
  in.sensor_inputs = {meas.xdd_h, meas.xdd_r, meas.xd_h, meas.xd_r, 0.0, 0.0, 0.0, 0.0};
  in.estimate_inputs =
      o.estimate_signals
          ? controller::Inputs<double>{e.xdd_h, e.xdd_r, e.xd_h, e.xd_r, e.f_i, e.fd_i, 0.0, 0.0}
          : controller::Inputs<double>{meas.xdd_h, meas.xdd_r, meas.xd_h, meas.xd_r, e.f_i, e.fd_i, 0.0, 0.0};
  in.sensor_signals_fitted = (meas.valid & kHumanAndRobotSignals) == kHumanAndRobotSignals;
  in.estimate = controller::estimate_health(e.status, 0, o.max_estimate_age_ticks);
  return in;
}

/// The estimator's sample from a measurement.
[[nodiscard]] inline estimator::bench::Sample<double> estimator_sample(const plant_sim::Measured& m) {
  return {m.x_r, m.xd_r, m.xdd_r, m.f_r, m.x_h, m.xd_h, m.xdd_h, m.f_i, m.valid, m.fresh};
}

}  // namespace lucid::tools
