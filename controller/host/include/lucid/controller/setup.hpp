// SPDX-License-Identifier: MIT
#pragma once
// Host wiring of the controller core from lucid's config: the supervisor's settings and the
// stability verdict (discrete closed loop) of every running mode.

#include <cstdint>
#include <string>

#include "lucid/config/config.hpp"
#include "lucid/controller/supervisor.hpp"

namespace lucid::controller {

/// "disabled" | "ff" | "ff_acc" | "full" -> Mode; throws ConfigError naming the value.
[[nodiscard]] Mode mode_from_name(const std::string& name);

/// mode_bit()s of FF, FF_ACC and FULL whose discrete closed loop (sample period, sensor delay,
/// actuator) is stable with `gains`.
[[nodiscard]] uint32_t stable_modes(const SystemConfig& c, const Gains<double>& gains);

/// Checks requested gains against the same ranges as the configuration keys they stand for
/// (robot.mass_kg, controller.kp_acc_kg, ...). Empty when all are allowed; otherwise names the
/// field, the value and what is allowed.
[[nodiscard]] std::string gains_range_error(const SystemConfig& c, const Gains<double>& gains);

/// The supervisor of config `c` (autostart in controller.mode when controller.autostart).
[[nodiscard]] SupervisorConfig<double> supervisor_config(const SystemConfig& c);

}  // namespace lucid::controller
