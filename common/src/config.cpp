// SPDX-License-Identifier: MIT
#include "lucid/common/config.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <sstream>

#include "lucid/common/toml_reader.hpp"

#ifndef LUCID_SOURCE_DIR
#error "LUCID_SOURCE_DIR must be defined by the build"
#endif

namespace lucid {
namespace {

std::string format_double(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  std::string s = os.str();
  // Keep it a TOML float, not an integer.
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string join(const std::vector<std::string>& parts, const std::string& sep) {
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) out += (i ? sep : "") + parts[i];
  return out;
}

double parse_double(const std::string& text) {
  if (text.empty()) throw ConfigError("empty value, expected a number");
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || errno == ERANGE) {
    throw ConfigError("'" + text + "' is not a number");
  }
  if (!std::isfinite(v)) throw ConfigError("'" + text + "' is not a finite number");
  return v;
}

int64_t parse_int(const std::string& text) {
  if (text.empty()) throw ConfigError("empty value, expected an integer");
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (end != text.c_str() + text.size() || errno == ERANGE) {
    throw ConfigError("'" + text + "' is not an integer");
  }
  return static_cast<int64_t>(v);
}

bool parse_bool(const std::string& text) {
  if (text == "true") return true;
  if (text == "false") return false;
  throw ConfigError("'" + text + "' is not a boolean (allowed: true, false)");
}

const std::string& single(const std::vector<std::string>& inputs) {
  if (inputs.size() != 1) throw ConfigError("expected one value, got an array");
  return inputs.front();
}

struct Range {
  double min;
  double max;
  bool min_open = false;  // true: (min, ...
};

std::string describe(const Range& r, const std::string& unit) {
  std::ostringstream os;
  os << (r.min_open ? "(" : "[") << r.min << ", " << r.max << "]" << (unit.empty() ? "" : " " + unit);
  return os.str();
}

void check_range(double v, const Range& r) {
  const bool low_ok = r.min_open ? v > r.min : v >= r.min;
  if (!low_ok || v > r.max) {
    throw ConfigError("value " + format_double(v) + " is out of range");
  }
}

std::vector<std::string> split_cli_array(const std::string& text) {
  std::string body = text;
  if (body.size() >= 2 && body.front() == '[' && body.back() == ']') {
    body = body.substr(1, body.size() - 2);
  }
  std::vector<std::string> out;
  std::string part;
  std::istringstream in(body);
  while (std::getline(in, part, ',')) {
    const auto b = part.find_first_not_of(" \t\"");
    const auto e = part.find_last_not_of(" \t\"");
    out.push_back(b == std::string::npos ? std::string{} : part.substr(b, e - b + 1));
  }
  if (out.size() == 1 && out.front().empty()) out.clear();
  return out;
}

/// What kind of TOML value `item` is, for "got ..." in messages.
std::string written_kind(const toml_reader::Item& item) {
  if (item.is_array) return "an array";
  if (!item.quoted.empty() && item.quoted.front()) return "a string";
  const std::string& v = item.values.front();
  return v == "true" || v == "false" ? "a boolean" : "a number";
}

/// Throws ConfigError (without the key) when `item` is not of `kind`.
void check_kind(const toml_reader::Item& item, ConfigKind kind) {
  const bool array_wanted = kind == ConfigKind::kNumberArray || kind == ConfigKind::kStringArray;
  const bool quotes_wanted = kind == ConfigKind::kString || kind == ConfigKind::kStringArray;
  bool ok = item.is_array == array_wanted;
  for (std::size_t i = 0; ok && i < item.values.size(); ++i) {
    const bool q = i < item.quoted.size() && item.quoted[i];
    const bool boolean = !q && (item.values[i] == "true" || item.values[i] == "false");
    ok = q == quotes_wanted && (quotes_wanted || boolean == (kind == ConfigKind::kBoolean));
  }
  if (!ok) {
    std::string got = written_kind(item);
    if (item.is_array && !array_wanted) got = "an array";
    if (item.is_array && array_wanted) got = "an array with an element of another type";
    throw ConfigError(item.text() + " is " + got + ", not " + lucid::describe(kind));
  }
}

}  // namespace

std::string describe(ConfigKind kind) {
  switch (kind) {
    case ConfigKind::kNumber:
      return "a number";
    case ConfigKind::kInteger:
      return "an integer";
    case ConfigKind::kBoolean:
      return "a boolean (true or false, no quotes)";
    case ConfigKind::kString:
      return "a \"string\" in double quotes";
    case ConfigKind::kNumberArray:
      return "an array of numbers [1.0, 2.0]";
    case ConfigKind::kStringArray:
      return "an array of \"strings\" [\"a\", \"b\"]";
  }
  return "?";
}

std::vector<std::string> all_sections() {
  return {"robot",       "human",     "coupling",  "actuator",   "loop",       "sensors",
          "human_force", "plant_sim", "estimator", "controller", "calibration"};
}

std::string default_config_path() { return std::string(LUCID_SOURCE_DIR) + "/config/bench.toml"; }

void ConfigSchema::add(ConfigEntry entry) {
  index_[entry.key] = entries_.size();
  entries_.push_back(std::move(entry));
}

ConfigSchema::ConfigSchema(SystemConfig& c) {
  const auto number = [this](const std::string& key, double& target_ref, Range range, const std::string& unit,
                             const std::string& help) {
    auto* const target = &target_ref;  // inner lambdas keep the pointer, not the reference
    add({key, unit, help, describe(range, unit),
         [target, range](const std::vector<std::string>& in) {
           const double v = parse_double(single(in));
           check_range(v, range);
           *target = v;
         },
         [target] { return format_double(*target); }, ConfigKind::kNumber});
  };
  const auto integer = [this](const std::string& key, int64_t& target_ref, int64_t min, int64_t max,
                              const std::string& help) {
    auto* const target = &target_ref;  // inner lambdas keep the pointer, not the reference
    add({key, "", help, "integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]",
         [target, min, max](const std::vector<std::string>& in) {
           const int64_t v = parse_int(single(in));
           if (v < min || v > max) {
             throw ConfigError("value " + std::to_string(v) + " is out of range");
           }
           *target = v;
         },
         [target] { return std::to_string(*target); }, ConfigKind::kInteger});
  };
  const auto flag = [this](const std::string& key, bool& target_ref, const std::string& help) {
    auto* const target = &target_ref;  // inner lambdas keep the pointer, not the reference
    add({key, "", help, "true or false",
         [target](const std::vector<std::string>& in) { *target = parse_bool(single(in)); },
         [target] { return std::string(*target ? "true" : "false"); }, ConfigKind::kBoolean});
  };
  const auto choice = [this](const std::string& key, std::string& target_ref, const std::vector<std::string>& allowed,
                             const std::string& help) {
    const std::string allowed_text = "one of: " + join(allowed, ", ");
    auto* const target = &target_ref;  // inner lambdas keep the pointer, not the reference
    add({key, "", help, allowed_text,
         [target, allowed, allowed_text](const std::vector<std::string>& in) {
           const std::string& v = single(in);
           if (std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
             throw ConfigError("'" + v + "' is not allowed, " + allowed_text);
           }
           *target = v;
         },
         [target] { return "\"" + *target + "\""; }, ConfigKind::kString});
  };
  const auto numbers = [this](const std::string& key, std::vector<double>& target_ref, Range range,
                              const std::string& unit, const std::string& help) {
    auto* const target = &target_ref;  // inner lambdas keep the pointer, not the reference
    add({key, unit, help, "array of up to 16 numbers in " + describe(range, unit),
         [target, range](const std::vector<std::string>& in) {
           if (in.size() > 16)
             throw ConfigError("array has " + std::to_string(in.size()) + " elements, at most 16 allowed");
           std::vector<double> out;
           for (std::size_t i = 0; i < in.size(); ++i) {
             try {
               const double v = parse_double(in[i]);
               check_range(v, range);
               out.push_back(v);
             } catch (const ConfigError& e) {
               throw ConfigError("element " + std::to_string(i) + ": " + e.what());
             }
           }
           *target = out;
         },
         [target] {
           std::vector<std::string> parts;
           parts.reserve(target->size());
           for (const double v : *target) parts.push_back(format_double(v));
           return "[" + join(parts, ", ") + "]";
         },
         ConfigKind::kNumberArray});
  };
  const auto names = [this](const std::string& key, std::vector<std::string>& target_ref,
                            const std::vector<std::string>& allowed, const std::string& help) {
    const std::string allowed_text = "array of distinct names from: " + join(allowed, ", ");
    auto* const target = &target_ref;  // inner lambdas keep the pointer, not the reference
    add({key, "", help, allowed_text,
         [target, allowed, allowed_text](const std::vector<std::string>& in) {
           for (std::size_t i = 0; i < in.size(); ++i) {
             if (std::find(allowed.begin(), allowed.end(), in[i]) == allowed.end()) {
               throw ConfigError("element " + std::to_string(i) + " '" + in[i] + "' is not allowed, " + allowed_text);
             }
             if (std::find(in.begin(), in.begin() + static_cast<std::ptrdiff_t>(i), in[i]) !=
                 in.begin() + static_cast<std::ptrdiff_t>(i)) {
               throw ConfigError("element " + std::to_string(i) + " '" + in[i] + "' appears twice");
             }
           }
           *target = in;
         },
         [target] {
           std::vector<std::string> parts;
           parts.reserve(target->size());
           for (const auto& v : *target) parts.push_back("\"" + v + "\"");
           return "[" + join(parts, ", ") + "]";
         },
         ConfigKind::kStringArray});
  };
  constexpr double kBig = 1e6;
  constexpr int64_t kMaxEstimateAgeTicks = 50;

  number("robot.mass_kg", c.robot.mass_kg, {0.01, 1000}, "kg", "robot mass m_r");
  number("robot.viscous_friction_n_s_per_m", c.robot.viscous_friction_n_s_per_m, {0, 1e4}, "N*s/m",
         "viscous friction of the robot cart to ground");
  number("robot.coulomb_friction_n", c.robot.coulomb_friction_n, {0, 1e4}, "N",
         "plant-sim: Coulomb friction F_c tanh(xd_r / v_c) of the robot cart (0 = none)");
  number("robot.coulomb_velocity_m_per_s", c.robot.coulomb_velocity_m_per_s, {1e-7, 1}, "m/s",
         "plant-sim: v_c of the Coulomb friction");
  number("human.mass_kg", c.human.mass_kg, {0, 1000, true}, "kg", "human mass m_h");
  number("coupling.stiffness_n_per_m", c.coupling.stiffness_n_per_m, {0, 1e7, true}, "N/m", "strap stiffness K");
  number("coupling.damping_n_s_per_m", c.coupling.damping_n_s_per_m, {0, 1e5}, "N*s/m", "strap damping c");
  choice("coupling.spring", c.coupling.spring, {"linear", "cubic", "quintic", "log"},
         "strap shape g(u): K u, K u0 (u/u0)^3, K u0 (u/u0)^5, K u0 sign(u) ln(1 + |u|/u0)");
  number("coupling.spring_reference_m", c.coupling.spring_reference_m, {1e-6, 1}, "m",
         "u0 of the nonlinear strap shapes (where they give K u0)");
  number("actuator.force_limit_n", c.actuator.force_limit_n, {0, 1e5, true}, "N",
         "actuator force saturation (symmetric)");
  number("actuator.bandwidth_hz", c.actuator.bandwidth_hz, {0, 1e4}, "Hz",
         "2nd-order actuator natural frequency (0 = ideal actuator)");
  number("actuator.damping_ratio", c.actuator.damping_ratio, {0, 10, true}, "", "2nd-order actuator damping ratio");
  number("actuator.command_timeout_s", c.actuator.command_timeout_s, {0, 10, true}, "s",
         "no command for this long: the drive applies zero force");
  number("loop.rate_hz", c.loop.rate_hz, {10, 100000}, "Hz", "control tick rate");
  number("loop.stream_timeout_s", c.loop.stream_timeout_s, {0.001, 60}, "s",
         "a sample stream silent this long is dead: another stream (a restarted producer) may take over; "
         "before that, a second stream is a conflict");
  number("sensors.imu_rate_hz", c.sensors.imu_rate_hz, {0, 100000, true}, "Hz", "IMU sample rate");
  number("sensors.encoder_resolution_m", c.sensors.encoder_resolution_m, {0, 0.01}, "m",
         "encoder quantisation step (0 = none)");
  number("sensors.velocity_noise_m_per_s", c.sensors.velocity_noise_m_per_s, {0, 10}, "m/s", "velocity noise std");
  number("sensors.acceleration_noise_m_per_s2", c.sensors.acceleration_noise_m_per_s2, {0, 100}, "m/s^2",
         "IMU acceleration noise std");
  number("sensors.force_noise_n", c.sensors.force_noise_n, {0, 1000}, "N", "load cell noise std");
  number("sensors.delay_s", c.sensors.delay_s, {0, 1}, "s", "measurement delay of every channel");
  number("sensors.position_delay_s", c.sensors.position_delay_s, {0, 0.0128}, "s",
         "extra delay of x_r and x_h (on top of delay_s)");
  number("sensors.velocity_delay_s", c.sensors.velocity_delay_s, {0, 0.0128}, "s", "extra delay of xd_r and xd_h");
  number("sensors.acceleration_delay_s", c.sensors.acceleration_delay_s, {0, 0.0128}, "s",
         "extra delay of xdd_r and xdd_h (the IMUs)");
  number("sensors.force_delay_s", c.sensors.force_delay_s, {0, 0.0128}, "s", "extra delay of f_i (the load cell)");
  flag("sensors.load_cell_fitted", c.sensors.load_cell_fitted, "a load cell measures f_i");
  flag("sensors.human_sensors_fitted", c.sensors.human_sensors_fitted, "human-side encoder and IMU are fitted");
  number("human_force.offset_n", c.human_force.offset_n, {-1e4, 1e4}, "N", "constant human force");
  numbers("human_force.amplitudes_n", c.human_force.amplitudes_n, {-1e4, 1e4}, "N",
          "amplitudes of the human force sines");
  numbers("human_force.frequencies_hz", c.human_force.frequencies_hz, {0, 1000}, "Hz",
          "frequencies of the human force sines");
  numbers("human_force.phases_rad", c.human_force.phases_rad, {-100, 100}, "rad", "phases of the human force sines");
  integer("plant_sim.seed", c.plant_sim.seed, 0, std::numeric_limits<int64_t>::max(), "seed of the sensor-noise RNG");
  integer("plant_sim.substeps", c.plant_sim.substeps, 1, 1000, "RK4 sub-steps per tick");
  number("plant_sim.initial_force_n", c.plant_sim.initial_force_n, {-1e4, 1e4}, "N", "spring preload at t = 0");
  number("plant_sim.duration_s", c.plant_sim.duration_s, {0, 1e7}, "s", "experiment length (0 = until stopped)");
  number("plant_sim.metrics_start_s", c.plant_sim.metrics_start_s, {0, 1e7}, "s",
         "the force and estimate metrics start here (skipping the controller's ramp-in)");
  choice("plant_sim.clock", c.plant_sim.clock, {"realtime", "lockstep"},
         "realtime: ticks at loop.rate_hz on the wall clock; lockstep: tick k+1 after command k");
  number("plant_sim.lockstep_timeout_s", c.plant_sim.lockstep_timeout_s, {0, 60, true}, "s",
         "lockstep: wait this long for a command before counting a timeout");
  number("plant_sim.startup_timeout_s", c.plant_sim.startup_timeout_s, {0, 600}, "s",
         "wait this long for the first command before starting (0 = do not wait)");
  choice("estimator.model", c.estimator.model,
         {"bench_random_walk", "agnostic", "bench_human_model", "adaptive", "nonlinear", "robot_force"},
         "bench_random_walk: two-mass model; agnostic: f_i as a state on the calibrated robot dynamics; "
         "bench_human_model: two-mass EKF with the human-force model; adaptive: stiffness, damping and "
         "offset as states; nonlinear: estimator.spring_model's strap, adaptive; robot_force: the robot "
         "alone, its actuator force from x_r (and f_r) (thesis Appendix B; f_i is not estimated)");
  names("estimator.measurements", c.estimator.measurements, {"x_r", "xd_r", "xdd_r", "x_h", "xd_h", "xdd_h", "f_i"},
        "measurements the filter may use (when also valid and fresh)");
  number("estimator.position_std_m", c.estimator.position_std_m, {0, 1, true}, "m", "R: position measurement std");
  number("estimator.velocity_std_m_per_s", c.estimator.velocity_std_m_per_s, {0, 100, true}, "m/s",
         "R: velocity measurement std");
  number("estimator.acceleration_std_m_per_s2", c.estimator.acceleration_std_m_per_s2, {0, 1000, true}, "m/s^2",
         "R: acceleration measurement std");
  number("estimator.force_std_n", c.estimator.force_std_n, {0, 1e4, true}, "N", "R: load cell std");
  number("estimator.human_force_rate_std_n_per_s", c.estimator.human_force_rate_std_n_per_s, {0, kBig, true},
         "N/sqrt(s)", "Q: random-walk intensity of the human force state");
  number("estimator.acceleration_process_std_m_per_s2", c.estimator.acceleration_process_std_m_per_s2, {0, kBig},
         "m/s^2/sqrt(s)", "Q: unmodelled acceleration of both masses");
  number("estimator.initial_force_std_n", c.estimator.initial_force_std_n, {0, kBig, true}, "N",
         "P0: std of the initial human force");
  number("estimator.stale_after_s", c.estimator.stale_after_s, {0, 10, true}, "s",
         "a sample older than this (sample_utime vs. the previous one) is flagged stale");
  number("estimator.nis_gate_probability", c.estimator.nis_gate_probability, {0, 0.5}, "",
         "outlier gate: an update whose NIS has a tail probability below this is rejected (0 = off)");
  number("estimator.measurement_delay_s", c.estimator.measurement_delay_s, {0, 0.1}, "s",
         "known delay of every measurement: the estimate is predicted ahead by it");
  number("estimator.position_delay_s", c.estimator.position_delay_s, {0, 0.0128}, "s",
         "known extra delay of x_r, x_h: each such row is mapped back to the state of then (bench model)");
  number("estimator.velocity_delay_s", c.estimator.velocity_delay_s, {0, 0.0128}, "s",
         "known extra delay of xd_r, xd_h (bench model)");
  number("estimator.acceleration_delay_s", c.estimator.acceleration_delay_s, {0, 0.0128}, "s",
         "known extra delay of xdd_r, xdd_h (bench model)");
  number("estimator.force_delay_s", c.estimator.force_delay_s, {0, 0.0128}, "s",
         "known extra delay of f_i (bench model)");
  choice("estimator.spring_model", c.estimator.spring_model, {"linear", "cubic", "quintic", "log"},
         "the strap shape the \"nonlinear\" model assumes (u0 = coupling.spring_reference_m)");
  number("estimator.stiffness_scale_rate_std", c.estimator.stiffness_scale_rate_std, {0, 100}, "1/sqrt(s)",
         "Q: random walk of the stiffness scale (EKF models)");
  number("estimator.damping_rate_std_n_s_per_m", c.estimator.damping_rate_std_n_s_per_m, {0, 1e6}, "N*s/m/sqrt(s)",
         "Q: random walk of the strap damping (EKF models)");
  number("estimator.offset_rate_std_n", c.estimator.offset_rate_std_n, {0, 1e6}, "N/sqrt(s)",
         "Q: random walk of the force offset (EKF models)");
  number("estimator.initial_scale_std", c.estimator.initial_scale_std, {0, 100}, "", "P0 of the stiffness scale");
  number("estimator.initial_damping_std_n_s_per_m", c.estimator.initial_damping_std_n_s_per_m, {0, 1e6}, "N*s/m",
         "P0 of the strap damping");
  number("estimator.initial_offset_std_n", c.estimator.initial_offset_std_n, {0, 1e6}, "N", "P0 of the force offset");
  flag("estimator.human_model", c.estimator.human_model,
       "adaptive/nonlinear: also use the human-force model row (always on in bench_human_model)");
  number("estimator.human_model_offset_n", c.estimator.human_model_offset_n, {-1e4, 1e4}, "N",
         "human-force model: offset");
  numbers("estimator.human_model_amplitudes_n", c.estimator.human_model_amplitudes_n, {-1e4, 1e4}, "N",
          "human-force model: sine amplitudes (at most 4)");
  numbers("estimator.human_model_frequencies_hz", c.estimator.human_model_frequencies_hz, {0, 1000}, "Hz",
          "human-force model: sine frequencies");
  numbers("estimator.human_model_phases_rad", c.estimator.human_model_phases_rad, {-100, 100}, "rad",
          "human-force model: sine phases");
  number("estimator.robot_force_jerk_std", c.estimator.robot_force_jerk_std, {0, 1e9, true}, "m/s^3/sqrt(Hz)",
         "robot_force: Q of the jerk");
  number("estimator.robot_force_rate_std", c.estimator.robot_force_rate_std, {0, 1e9, true}, "N/s/sqrt(Hz)",
         "robot_force: Q of the actuator-force random walk");
  number("estimator.robot_force_unmodelled_std_n", c.estimator.robot_force_unmodelled_std_n, {0, 1e6, true}, "N",
         "robot_force: std of Newton's law as a pseudo-measurement (unmodelled friction)");
  number("estimator.human_model_std_n", c.estimator.human_model_std_n, {0, 1e6, true}, "N",
         "R of the human-force model row (small: trust the model)");
  choice("controller.mode", c.controller.mode, {"disabled", "ff", "ff_acc", "full"},
         "disabled: zero force (robot passive); ff; ff_acc; full");
  auto& cal = c.calibration;
  number("calibration.effective_mass_kg", cal.effective_mass_kg, {0, 1000, true}, "kg", "fitted effective robot mass");
  number("calibration.viscous_n_s_per_m", cal.viscous_n_s_per_m, {-1e5, 1e5}, "N*s/m", "fitted viscous friction");
  number("calibration.coulomb_n", cal.coulomb_n, {-1e4, 1e4}, "N", "fitted Coulomb friction");
  number("calibration.coulomb_velocity_m_per_s", cal.coulomb_velocity_m_per_s, {0, 10, true}, "m/s",
         "velocity scale of the smooth Coulomb term");
  number("calibration.force_offset_n", cal.force_offset_n, {-1e5, 1e5}, "N", "fitted f_r / f_i sensor offset");
  number("calibration.position_std_m", cal.position_std_m, {0, 1, true}, "m", "R: position");
  number("calibration.velocity_std_m_per_s", cal.velocity_std_m_per_s, {0, 100, true}, "m/s", "R: velocity");
  number("calibration.acceleration_std_m_per_s2", cal.acceleration_std_m_per_s2, {0, 1e4, true}, "m/s^2",
         "R: acceleration (dynamics residual / mass)");
  number("calibration.acceleration_process_std_m_per_s2", cal.acceleration_process_std_m_per_s2, {0, 1e4},
         "m/s^2/sqrt(s)", "Q: unmodelled acceleration");
  number("calibration.force_jerk_std", cal.force_jerk_std, {0, 1e9, true}, "N/s^2/sqrt(Hz)",
         "Q: random walk of the interaction-force rate");
  number("calibration.output_lead_s", cal.output_lead_s, {0, 0.1}, "s",
         "fitted lag of the robot signals behind the force: the estimate is predicted ahead by it");
  flag("calibration.strap_enabled", cal.strap_enabled, "use the fitted strap model as a pseudo-measurement");
  flag("calibration.regression_enabled", cal.regression_enabled,
       "use the fitted regression of every measured signal as a pseudo-measurement of f_i");
  flag("calibration.regression_replaces_dynamics", cal.regression_replaces_dynamics,
       "the regression replaces the acceleration row (it contains the robot dynamics)");
  numbers("calibration.regression_coefficients", cal.regression_coefficients, {-1e9, 1e9}, "",
          "regression coefficients, 11 (f_r, xdd_r, xd_r, tanh, 1, p, p^2, p^3, xd_h, xdd_h, x_r - x_h)");
  number("calibration.regression_position_mean_m", cal.regression_position_mean_m, {-1e3, 1e3}, "m",
         "position normalisation of the regression: mean");
  number("calibration.regression_position_scale_m", cal.regression_position_scale_m, {1e-9, 1e3, true}, "m",
         "position normalisation of the regression: scale");
  number("calibration.regression_position_min_m", cal.regression_position_min_m, {-1e3, 1e3}, "m",
         "the regression clamps x_r to the training range: low end");
  number("calibration.regression_position_max_m", cal.regression_position_max_m, {-1e3, 1e3}, "m",
         "the regression clamps x_r to the training range: high end");
  number("calibration.regression_std_n", cal.regression_std_n, {0, 1e5, true}, "N", "residual of the regression fit");
  number("calibration.strap_stiffness_n_per_m", cal.strap_stiffness_n_per_m, {-1e7, 1e7}, "N/m", "fitted strap K");
  number("calibration.strap_damping_n_s_per_m", cal.strap_damping_n_s_per_m, {-1e6, 1e6}, "N*s/m", "fitted strap c");
  number("calibration.strap_offset_n", cal.strap_offset_n, {-1e6, 1e6}, "N", "fitted strap offset");
  number("calibration.strap_std_n", cal.strap_std_n, {0, 1e5, true}, "N", "strap fit residual");
  number("calibration.fit_residual_rms_n", cal.fit_residual_rms_n, {0, 1e6}, "N", "report: dynamics fit residual");
  integer("calibration.fit_samples", cal.fit_samples, 0, std::numeric_limits<int64_t>::max(),
          "report: samples used by the fit");
  number("controller.kp_acc_kg", c.controller.kp_acc_kg, {-kBig, kBig}, "kg",
         "K_p,a (may be negative: critical damping with K_p,f > 0 needs m_r + K_p,a < m_r)");
  number("controller.ki_acc_n_s_per_m", c.controller.ki_acc_n_s_per_m, {0, kBig}, "N*s/m", "K_i,a");
  number("controller.kp_force", c.controller.kp_force, {0, kBig}, "", "K_p,f");
  number("controller.kd_force_s", c.controller.kd_force_s, {0, kBig}, "s", "K_d,f");
  number("controller.slew_rate_n_per_s", c.controller.slew_rate_n_per_s, {0, 1e9}, "N/s",
         "slew-rate limit of the command (0 = none)");
  choice("controller.signal_source", c.controller.signal_source, {"estimate", "sensor"},
         "where xd/xdd of both masses come from: the estimator's state or the raw sensors");
  number("controller.status_rate_hz", c.controller.status_rate_hz, {0, 1000, true}, "Hz",
         "rate of controller_status_t");
  flag("controller.autostart", c.controller.autostart,
       "arm and run in controller.mode as soon as the inputs are healthy (simulation); false: wait for requests");
  number("controller.mode_ramp_s", c.controller.mode_ramp_s, {1e-4, 10}, "s",
         "bumpless: a control term fades in or out over this when the mode changes");
  number("controller.fault_ramp_s", c.controller.fault_ramp_s, {1e-4, 1}, "s",
         "on a fault the command ramps linearly to zero within this");
  number("controller.max_sample_age_s", c.controller.max_sample_age_s, {0, 10}, "s",
         "a sensor sample older than this on arrival is a fault (0 = not checked: lockstep)");
  integer("controller.max_seq_gap", c.controller.max_seq_gap, 0, 1000000,
          "more sensor samples missing in a row than this is a fault");
  integer("controller.max_estimate_age_ticks", c.controller.max_estimate_age_ticks, 0, kMaxEstimateAgeTicks,
          "an estimate more ticks behind the sample than this is stale (the command then degrades or stops "
          "within this many ticks of the estimator's death)");
  number("controller.estimate_wait_s", c.controller.estimate_wait_s, {0, 60}, "s",
         "a sample waits this long for its estimate before the controller answers without it");
  choice("controller.on_estimate_loss", c.controller.on_estimate_loss, {"degrade", "stop"},
         "stale or diverged estimate: degrade (drop force feedback, FF+acc on the sensors) or stop (fault)");
  number("controller.recover_after_s", c.controller.recover_after_s, {0, 60}, "s",
         "degraded: after the estimate is healthy this long the force feedback fades back in (0 = only a "
         "run request leaves the degraded state)");
  number("controller.sample_timeout_s", c.controller.sample_timeout_s, {0.001, 10}, "s",
         "no sensor sample for this long while engaged is a fault (a dead or stalled sample source)");
  number("controller.request_rate_hz", c.controller.request_rate_hz, {0.1, 1000}, "Hz",
         "requests beyond this sustained rate are dropped unread (disarm has a budget of its own)");
  number("controller.request_burst", c.controller.request_burst, {1, 1000}, "",
         "requests allowed at once before the rate limit applies");
  number("controller.max_estimate_n", c.controller.max_estimate_n, {1, 1e6}, "N",
         "plausibility: an estimate with |f_i| above this is refused");
  number("controller.max_estimate_step_n", c.controller.max_estimate_step_n, {0.01, 1e6}, "N",
         "plausibility: an estimate whose f_i moves more than this per tick is refused");
  number("controller.max_estimate_rate_n_per_s", c.controller.max_estimate_rate_n_per_s, {1, 1e9}, "N/s",
         "plausibility: an estimate with |fd_i| above this is refused");
  number("controller.max_speed_m_per_s", c.controller.max_speed_m_per_s, {0.01, 1e4}, "m/s",
         "plausibility: a sample or estimate with a velocity beyond this is refused (absurd input)");
  number("controller.max_acceleration_m_per_s2", c.controller.max_acceleration_m_per_s2, {0.1, 1e6}, "m/s^2",
         "plausibility: a sample or estimate with an acceleration beyond this is refused (absurd input)");
}

const ConfigEntry* ConfigSchema::find(const std::string& key) const {
  const auto it = index_.find(key);
  return it == index_.end() ? nullptr : &entries_[it->second];
}

void ConfigSchema::apply_text(const std::string& text, const std::string& origin) {
  for (const auto& item : toml_reader::parse(text, origin)) {
    const ConfigEntry* entry = find(item.key);
    const std::string where = origin + ":" + std::to_string(item.line) + ": ";
    if (entry == nullptr) {
      const auto dot = item.key.find('.');
      const std::string section = dot == std::string::npos ? std::string{} : item.key.substr(0, dot + 1);
      std::vector<std::string> known;
      for (const auto& e : entries_) {
        if (!section.empty() && e.key.rfind(section, 0) == 0) known.push_back(e.key.substr(section.size()));
      }
      throw ConfigError(
          where + "unknown key '" + item.key + "'" +
          (known.empty() ? std::string(" (unknown section)")
                         : " (known in [" + section.substr(0, section.size() - 1) + "]: " + join(known, ", ") + ")"));
    }
    try {
      check_kind(item, entry->kind);
      entry->assign(item.values);
    } catch (const ConfigError& e) {
      throw ConfigError(where + item.key + ": " + e.what() + " (allowed: " + entry->allowed + ")");
    }
  }
}

void ConfigSchema::apply_file(const std::string& path) {
  // Only a regular file, and only up to kMaxConfigBytes: a directory or /dev/null would give
  // the defaults without a word, /dev/zero would never end.
  const std::string what = "config file '" + path + "'";
  const std::string allowed =
      " (allowed: a regular TOML file of at most " + std::to_string(kMaxConfigBytes >> 20U) + " MiB)";
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    throw ConfigError("cannot read config file '" + path + "': " + std::strerror(errno));
  }
  if (S_ISDIR(st.st_mode)) throw ConfigError(what + " is a directory" + allowed);
  if (!S_ISREG(st.st_mode)) {
    const char* type = S_ISCHR(st.st_mode)    ? "a character device"
                       : S_ISBLK(st.st_mode)  ? "a block device"
                       : S_ISFIFO(st.st_mode) ? "a pipe"
                       : S_ISSOCK(st.st_mode) ? "a socket"
                                              : "not a regular file";
    throw ConfigError(what + " is " + type + allowed);
  }
  if (static_cast<std::size_t>(st.st_size) > kMaxConfigBytes) {
    throw ConfigError(what + " is " + std::to_string(st.st_size) + " bytes" + allowed);
  }
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw ConfigError("cannot read config file '" + path + "': " + std::strerror(errno));
  std::string text;
  char buffer[1U << 14U];
  for (;;) {  // bounded also when stat's size lies (files in /proc report 0)
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      throw ConfigError("cannot read config file '" + path + "': " + std::strerror(e));
    }
    if (n == 0) break;
    text.append(buffer, static_cast<std::size_t>(n));
    if (text.size() > kMaxConfigBytes) {
      ::close(fd);
      std::string message = what;
      message.append(" is over ").append(std::to_string(kMaxConfigBytes)).append(" bytes").append(allowed);
      throw ConfigError(message);
    }
  }
  ::close(fd);
  apply_text(text, path);
}

void ConfigSchema::apply_value(const std::string& key, const std::string& value, const std::string& origin) {
  const ConfigEntry* entry = find(key);
  if (entry == nullptr) throw ConfigError(origin + ": unknown key '" + key + "'");
  const bool is_array = entry->allowed.rfind("array", 0) == 0;
  try {
    entry->assign(is_array ? split_cli_array(value) : std::vector<std::string>{value});
  } catch (const ConfigError& e) {
    throw ConfigError(origin + " " + value + ": " + e.what() + " (allowed: " + entry->allowed + ")");
  }
}

std::string ConfigSchema::to_toml() const {
  // Sections in order of first appearance, each once (TOML forbids a repeated [section]).
  std::vector<std::string> order;
  std::map<std::string, std::string> body;
  for (const auto& e : entries_) {
    const auto dot = e.key.find('.');
    const std::string s = e.key.substr(0, dot);
    if (body.count(s) == 0) order.push_back(s);
    body[s] += e.key.substr(dot + 1) + " = " + e.show() + "\n";
  }
  std::ostringstream out;
  for (std::size_t i = 0; i < order.size(); ++i)
    out << (i > 0 ? "\n" : "") << "[" << order[i] << "]\n" << body[order[i]];
  return out.str();
}

void validate(const SystemConfig& c) {
  if (c.estimator.measurements.empty()) {
    throw ConfigError(
        "estimator.measurements = []: the estimator needs at least one measurement (allowed: a non-empty array of "
        "distinct names from: x_r, xd_r, xdd_r, x_h, xd_h, xdd_h, f_i)");
  }
  const auto& hf = c.human_force;
  if (hf.amplitudes_n.size() != hf.frequencies_hz.size() || hf.amplitudes_n.size() != hf.phases_rad.size()) {
    throw ConfigError("human_force: amplitudes_n, frequencies_hz and phases_rad must have the same length (got " +
                      std::to_string(hf.amplitudes_n.size()) + ", " + std::to_string(hf.frequencies_hz.size()) + ", " +
                      std::to_string(hf.phases_rad.size()) + ")");
  }
  const auto& e = c.estimator;
  if (e.human_model_amplitudes_n.size() != e.human_model_frequencies_hz.size() ||
      e.human_model_amplitudes_n.size() != e.human_model_phases_rad.size() || e.human_model_amplitudes_n.size() > 4) {
    throw ConfigError(
        "estimator.human_model_amplitudes_n, _frequencies_hz and _phases_rad must have the same length, "
        "at most 4 (got " +
        std::to_string(e.human_model_amplitudes_n.size()) + ", " + std::to_string(e.human_model_frequencies_hz.size()) +
        ", " + std::to_string(e.human_model_phases_rad.size()) + ")");
  }
  if (c.robot.coulomb_friction_n > 0.0) {
    // Near xd_r = 0 the friction is a damper of F_c / v_c: RK4 needs its step below ~2 m_r v_c / F_c.
    const double tau_s = c.robot.mass_kg * c.robot.coulomb_velocity_m_per_s / c.robot.coulomb_friction_n;
    const double step_s = 1.0 / (c.loop.rate_hz * static_cast<double>(c.plant_sim.substeps));
    if (step_s > 2.0 * tau_s) {
      throw ConfigError("robot.coulomb_friction_n = " + format_double(c.robot.coulomb_friction_n) +
                        " with coulomb_velocity_m_per_s = " + format_double(c.robot.coulomb_velocity_m_per_s) +
                        " needs an RK4 step under " + format_double(2.0 * tau_s) + " s: set plant_sim.substeps >= " +
                        std::to_string(static_cast<int64_t>(std::ceil(1.0 / (c.loop.rate_hz * 2.0 * tau_s)))));
    }
  }
  if (c.sensors.imu_rate_hz > c.loop.rate_hz) {
    throw ConfigError("sensors.imu_rate_hz = " + format_double(c.sensors.imu_rate_hz) + " exceeds loop.rate_hz = " +
                      format_double(c.loop.rate_hz) + " (the IMU is sampled by the loop: allowed up to the loop rate)");
  }
  if (c.actuator.bandwidth_hz * 2.0 * M_PI / (c.loop.rate_hz * static_cast<double>(c.plant_sim.substeps)) > 0.5) {
    throw ConfigError("actuator.bandwidth_hz = " + format_double(c.actuator.bandwidth_hz) +
                      " is too fast for loop.rate_hz * plant_sim.substeps (RK4 step must resolve it: "
                      "increase plant_sim.substeps)");
  }
  const double coupling_hz =
      std::sqrt(c.coupling.stiffness_n_per_m / std::min(c.robot.mass_kg, c.human.mass_kg)) / (2.0 * M_PI);
  if (coupling_hz * 2.0 * M_PI / (c.loop.rate_hz * static_cast<double>(c.plant_sim.substeps)) > 0.5) {
    throw ConfigError("coupling.stiffness_n_per_m = " + format_double(c.coupling.stiffness_n_per_m) + " gives a " +
                      format_double(coupling_hz) + " Hz mode the RK4 step cannot resolve: increase plant_sim.substeps");
  }
  if (c.estimator.model == "agnostic" && c.controller.signal_source == "estimate") {
    throw ConfigError(
        "controller.signal_source = \"estimate\" needs estimator.model = \"bench_random_walk\": the \"agnostic\" "
        "model does not estimate the human's motion (allowed with \"agnostic\": signal_source = \"sensor\")");
  }
  if (c.sensors.delay_s * c.loop.rate_hz > 10000.0) {
    throw ConfigError("sensors.delay_s = " + format_double(c.sensors.delay_s) + " is over 10000 ticks");
  }
}

CliConfig::CliConfig(CLI::App& app, SystemConfig& config, const std::vector<std::string>& cli_sections)
    : config_(config), schema_(config), app_(app) {
  app.add_option("-c,--config", files_,
                 "TOML config file(s), applied in order (default: " + default_config_path() + ")")
      ->type_name("FILE");
  for (const auto& entry : schema_.entries()) {
    const std::string section = entry.key.substr(0, entry.key.find('.'));
    if (std::find(cli_sections.begin(), cli_sections.end(), section) == cli_sections.end()) continue;
    std::string help =
        entry.help + (entry.unit.empty() ? "" : " [" + entry.unit + "]") + " (default " + entry.show() + ")";
    app.add_option("--" + entry.key, overrides_[entry.key], help)
        ->type_name("VALUE")
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast)  // scripts set defaults, users override
        ->group("Config (" + section + ")");
  }
}

void CliConfig::resolve() { resolve_over("", ""); }

void CliConfig::resolve_over(const std::string& base_toml, const std::string& base_origin) {
  std::vector<std::string> files = files_;
  if (!base_toml.empty()) {
    schema_.apply_text(base_toml, base_origin);
  } else if (files.empty()) {
    std::ifstream probe(default_config_path());
    if (probe) files.push_back(default_config_path());
  }
  for (const auto& f : files) schema_.apply_file(f);
  files_used_ = files;
  for (const auto& [key, value] : overrides_) {
    if (app_.count("--" + key) > 0) schema_.apply_value(key, value, "--" + key);
  }
  validate(config_);
}

}  // namespace lucid
