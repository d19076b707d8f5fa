// SPDX-License-Identifier: MIT
#pragma once
// The one configuration of a lucid process set. Every process reads the same TOML file(s)
// (config/bench.toml), so physical parameters are written once. Each package owns the table
// of its sections (lucid/common/bench_params.hpp, lucid/plant_sim/params.hpp,
// lucid/estimator/params.hpp, lucid/controller/params.hpp, lucid/hw_bridge/params.hpp): every
// key's default, range, unit
// and help; unknown keys and bad values are errors that name the key, the value and what is
// allowed. Command-line options `--section.key VALUE` override the files. Setup-time only:
// this header throws lucid::ConfigError, never on a hot path.

#include <map>
#include <string>
#include <vector>

#include "lucid/common/bench_params.hpp"
#include "lucid/common/config_error.hpp"
#include "lucid/common/params.hpp"
#include "lucid/controller/params.hpp"
#include "lucid/estimator/params.hpp"
#include "lucid/hw_bridge/params.hpp"
#include "lucid/plant_sim/params.hpp"

namespace CLI {
class App;
}

namespace lucid {

/// Everything, in one struct; sections map to [robot], [human], ... in the TOML file.
struct SystemConfig {
  RobotParams robot;
  HumanParams human;
  CouplingParams coupling;
  ActuatorParams actuator;
  LoopParams loop;
  SensorParams sensors;
  HumanForceParams human_force;
  PlantSimParams plant_sim;
  EstimatorParams estimator;
  ControllerParams controller;
  CalibrationParams calibration;
  BoardParams board;
};

/// Calls f(table, section) for every section of `c` (a SystemConfig, const or not), in file order.
template <class Config, class F>
void for_each_section(Config& c, F&& f) {
  f(robot_table(), c.robot);
  f(human_table(), c.human);
  f(coupling_table(), c.coupling);
  f(actuator_table(), c.actuator);
  f(loop_table(), c.loop);
  f(sensors_table(), c.sensors);
  f(human_force_table(), c.human_force);
  f(plant_sim_table(), c.plant_sim);
  f(estimator_table(), c.estimator);
  f(controller_table(), c.controller);
  f(calibration_table(), c.calibration);
  f(board_table(), c.board);
}

/// The registry of every key of a SystemConfig (bound to one instance).
class ConfigSchema : public ParamRegistry {
 public:
  explicit ConfigSchema(SystemConfig& config);
};

/// Each section's own checks (its table's), then the checks across sections (e.g. the IMU rate
/// may not exceed the loop rate) for every process. Throws ConfigError.
void validate(const SystemConfig& config);

/// Adds `--config FILE` (repeatable) and `--section.key VALUE` for every key of the given
/// sections to `app`. After app.parse(), call CliConfig::resolve().
class CliConfig {
 public:
  CliConfig(CLI::App& app, SystemConfig& config, const std::vector<std::string>& cli_sections);
  /// Files first (in the order given; config/bench.toml of the source tree when none is
  /// given and it exists), then command-line overrides, then validate(). Throws ConfigError.
  void resolve();
  /// Like resolve(), but starts from `base_toml` (e.g. the configuration a log was recorded
  /// with) instead of the default file; files given with --config and overrides still apply.
  void resolve_over(const std::string& base_toml, const std::string& base_origin);
  /// True when --config was given.
  [[nodiscard]] bool has_files() const { return !files_.empty(); }
  [[nodiscard]] const std::vector<std::string>& files_used() const { return files_used_; }
  [[nodiscard]] const ConfigSchema& schema() const { return schema_; }

 private:
  SystemConfig& config_;
  ConfigSchema schema_;
  std::vector<std::string> files_;
  std::vector<std::string> files_used_;
  std::map<std::string, std::string> overrides_;
  CLI::App& app_;
};

/// Every section name, in file order (processes accept all of them, so one file and one
/// set of `--section.key` overrides serve the whole process set).
[[nodiscard]] std::vector<std::string> all_sections();

/// Path of config/bench.toml in the source tree this binary was built from.
[[nodiscard]] std::string default_config_path();

/// docs/parameters.md: every key of every section, from the tables.
[[nodiscard]] std::string parameter_reference();

}  // namespace lucid
