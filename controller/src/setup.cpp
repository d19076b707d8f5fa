// SPDX-License-Identifier: MIT
#include "lucid/controller/setup.hpp"

#include "lucid/controller/stability.hpp"

namespace lucid::controller {

Mode mode_from_name(const std::string& name) {
  if (name == "disabled") return Mode::kDisabled;
  if (name == "ff") return Mode::kFF;
  if (name == "ff_acc") return Mode::kFFAcc;
  if (name == "full") return Mode::kFull;
  throw ConfigError("controller.mode: '" + name + "' is not allowed, one of: disabled, ff, ff_acc, full");
}

uint32_t stable_modes(const SystemConfig& c, const Gains<double>& gains) {
  uint32_t mask = 0U;
  for (const char* mode : {"ff", "ff_acc", "full"}) {
    SystemConfig probe = c;
    probe.controller.mode = mode;
    LoopModel m = loop_model(probe);
    m.gains = gains;
    if (discrete_stable(m)) mask |= mode_bit(mode_from_name(mode));
  }
  return mask;
}

SupervisorConfig<double> supervisor_config(const SystemConfig& c) {
  const Gains<double> gains{c.robot.mass_kg, c.controller.kp_acc_kg, c.controller.ki_acc_n_s_per_m,
                            c.controller.kp_force, c.controller.kd_force_s};
  const Mode mode = mode_from_name(c.controller.mode);
  return {gains,
          stable_modes(c, gains),
          Limits<double>{c.actuator.force_limit_n, c.controller.slew_rate_n_per_s},
          1.0 / c.loop.rate_hz,
          c.controller.mode_ramp_s,
          c.controller.fault_ramp_s,
          c.controller.max_sample_age_s,
          c.controller.max_seq_gap,
          c.controller.on_estimate_loss == "stop" ? OnEstimateLoss::kStop : OnEstimateLoss::kDegrade,
          c.controller.signal_source == "estimate",
          c.controller.autostart ? mode : Mode::kDisabled};
}

}  // namespace lucid::controller
