// SPDX-License-Identifier: MIT
#include "lucid/controller/setup.hpp"

#include <cmath>
#include <cstdio>
#include <iterator>
#include <utility>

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

std::string gains_range_error(const SystemConfig& c, const Gains<double>& gains) {
  SystemConfig probe = c;
  const ConfigSchema schema(probe);
  const std::pair<const char*, double> fields[] = {{"robot.mass_kg", gains.robot_mass_kg},
                                                   {"controller.kp_acc_kg", gains.kp_acc_kg},
                                                   {"controller.ki_acc_n_s_per_m", gains.ki_acc_n_s_per_m},
                                                   {"controller.kp_force", gains.kp_force},
                                                   {"controller.kd_force_s", gains.kd_force_s}};
  const char* const names[] = {"robot_mass_kg", "kp_acc_kg", "ki_acc_n_s_per_m", "kp_force", "kd_force_s"};
  for (std::size_t i = 0; i < std::size(fields); ++i) {
    const ConfigEntry* entry = schema.find(fields[i].first);
    char text[64];
    std::snprintf(text, sizeof text, "%.17g", fields[i].second);
    if (!std::isfinite(fields[i].second)) return std::string(names[i]) + " = " + text + ": not finite";
    try {
      entry->assign({text});
    } catch (const ConfigError&) {
      return std::string(names[i]) + " = " + text + " is out of range: allowed " + entry->allowed + " (as " +
             fields[i].first + ")";
    }
  }
  return {};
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
          c.controller.autostart ? mode : Mode::kDisabled,
          static_cast<int64_t>(std::llround(c.controller.recover_after_s * c.loop.rate_hz))};
}

}  // namespace lucid::controller
