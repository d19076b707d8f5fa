// SPDX-License-Identifier: MIT
#include "lucid/config/config.hpp"

#include <gtest/gtest.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace lucid {
namespace {

std::string error_of(const std::string& text) {
  SystemConfig c;
  ConfigSchema s(c);
  try {
    s.apply_text(text, "test.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return {};
}

TEST(Config, CompiledDefaultsEqualBenchToml) {
  // The compiled defaults and config/bench.toml must describe the same bench: a process that
  // runs without the file behaves like one that reads it.
  SystemConfig defaults;
  ConfigSchema default_schema(defaults);
  SystemConfig from_file;
  ConfigSchema file_schema(from_file);
  file_schema.apply_file(std::string(LUCID_SOURCE_DIR) + "/config/bench.toml");
  EXPECT_EQ(default_schema.to_toml(), file_schema.to_toml());
}

TEST(Config, EveryDefaultIsAllowedByItsOwnRow) {
  // The tables' defaults go through the same checks as a file's values: a default outside its
  // own range, or defaults that break a section's check, fail here.
  SystemConfig defaults;
  const std::string text = ConfigSchema(defaults).to_toml();
  SystemConfig loaded;
  ConfigSchema schema(loaded);
  EXPECT_NO_THROW(schema.apply_text(text, "defaults"));
  EXPECT_NO_THROW(validate(loaded));
  for (const auto& e : schema.entries()) EXPECT_EQ(e.show(), e.default_value) << e.key;
}

TEST(Config, EachPackageOwnsItsSections) {
  // The sections, in file order, each from its package's table, and each key exactly once.
  EXPECT_EQ(all_sections(),
            (std::vector<std::string>{"robot", "human", "coupling", "actuator", "loop", "sensors", "human_force",
                                      "plant_sim", "estimator", "controller", "calibration", "board"}));
  EXPECT_EQ(estimator_table().section(), "estimator");
  EXPECT_EQ(calibration_table().section(), "calibration");
  EXPECT_EQ(controller_table().section(), "controller");
  EXPECT_EQ(plant_sim_table().section(), "plant_sim");
  EXPECT_EQ(board_table().section(), "board");
  SystemConfig c;
  const ConfigSchema schema(c);
  std::size_t rows = 0;
  for_each_section(c, [&rows](const auto& table, auto&) { rows += table.rows().size(); });
  EXPECT_EQ(schema.entries().size(), rows);
}

TEST(Config, ToTomlReadsBackAsTheSameConfiguration) {
  // What a run record stores (run_info_t.config_toml) must load as exactly that configuration.
  SystemConfig changed;
  ConfigSchema schema(changed);
  schema.apply_value("robot.mass_kg", "3.25", "test");
  schema.apply_value("controller.mode", "ff_acc", "test");
  schema.apply_value("human_force.amplitudes_n", "1,2.5,0.125", "test");
  schema.apply_value("calibration.output_lead_s", "0.0004", "test");
  const std::string text = schema.to_toml();
  SystemConfig loaded;
  ConfigSchema loaded_schema(loaded);
  loaded_schema.apply_text(text, "record");
  EXPECT_EQ(loaded_schema.to_toml(), text);
  EXPECT_EQ(loaded.robot.mass_kg, 3.25);
  EXPECT_EQ(loaded.controller.mode, "ff_acc");
  EXPECT_EQ(loaded.human_force.amplitudes_n[2], 0.125);
}

TEST(Config, BenchTomlSetsEveryKey) {
  // Every registered key appears in bench.toml, so the file documents the whole system.
  SystemConfig c;
  ConfigSchema s(c);
  std::ifstream in(std::string(LUCID_SOURCE_DIR) + "/config/bench.toml");
  std::stringstream text;
  text << in.rdbuf();
  std::string section;
  std::set<std::string> keys;
  std::string line;
  while (std::getline(text, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (line[0] == '[') {
      section = line.substr(1, line.find(']') - 1);
      continue;
    }
    const auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    std::string key = line.substr(0, eq);
    key.erase(key.find_last_not_of(' ') + 1);
    keys.insert(section + "." + key);
  }
  for (const auto& e : s.entries()) EXPECT_TRUE(keys.count(e.key)) << e.key << " is not in bench.toml";
}

TEST(Config, ParsesSectionsArraysStringsAndComments) {
  SystemConfig c;
  ConfigSchema s(c);
  s.apply_text(
      "# comment\n[robot]\nmass_kg = 20.5 # trailing\n[human_force]\namplitudes_n = [1.0,\n 2.0]\n"
      "frequencies_hz = [0.1, 0.2]\nphases_rad = [0, 0]\n[controller]\nmode = \"ff\"\n"
      "[sensors]\nload_cell_fitted = false\n[plant_sim]\nseed = 42\n",
      "t");
  EXPECT_DOUBLE_EQ(c.robot.mass_kg, 20.5);
  EXPECT_EQ(c.human_force.amplitudes_n, (std::vector<double>{1.0, 2.0}));
  EXPECT_EQ(c.controller.mode, "ff");
  EXPECT_FALSE(c.sensors.load_cell_fitted);
  EXPECT_EQ(c.plant_sim.seed, 42);
  EXPECT_NO_THROW(validate(c));
}

TEST(Config, UnknownKeyNamesKeyLineAndKnownKeys) {
  const std::string e = error_of("[robot]\nmass_kg = 3\nmas_kg = 3\n");
  EXPECT_NE(e.find("test.toml:3"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'robot.mas_kg'"), std::string::npos) << e;
  EXPECT_NE(e.find("mass_kg"), std::string::npos) << e;
}

TEST(Config, UnknownSectionIsAnError) {
  const std::string e = error_of("[robto]\nmass_kg = 3\n");
  EXPECT_NE(e.find("unknown key 'robto.mass_kg'"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown section"), std::string::npos) << e;
}

TEST(Config, OutOfRangeNamesValueAndAllowedRange) {
  const std::string e = error_of("[robot]\nmass_kg = -1\n");
  EXPECT_NE(e.find("robot.mass_kg"), std::string::npos) << e;
  EXPECT_NE(e.find("-1"), std::string::npos) << e;
  EXPECT_NE(e.find("[0.01, 1000] kg"), std::string::npos) << e;
}

TEST(Config, AnUnderflowingValueIsANumberAndAnOverflowingOneIsNot) {
  // strtod reports both with ERANGE; only the overflow is not the number written (found by
  // fuzzing the CSV reader, which shared the mistake).
  SystemConfig c;
  ConfigSchema s(c);
  s.apply_text("[robot]\nviscous_friction_n_s_per_m = 1e-310\n", "test.toml");
  EXPECT_EQ(c.robot.viscous_friction_n_s_per_m, std::strtod("1e-310", nullptr));
  EXPECT_GT(c.robot.viscous_friction_n_s_per_m, 0.0);
  EXPECT_NE(error_of("[robot]\nviscous_friction_n_s_per_m = 1e400\n"), "");
}

TEST(Config, BadValuesAreErrors) {
  EXPECT_NE(error_of("[robot]\nmass_kg = \"heavy\"\n").find("not a number"), std::string::npos);
  EXPECT_NE(error_of("[robot]\nmass_kg = heavy\n").find("strings need double quotes"), std::string::npos);
  EXPECT_NE(error_of("[robot]\nmass_kg = nan\n").find("not a finite number"), std::string::npos);
  EXPECT_NE(error_of("[plant_sim]\nseed = 1.5\n").find("not an integer"), std::string::npos);
  EXPECT_NE(error_of("[sensors]\nload_cell_fitted = \"yes\"\n").find("not a boolean"), std::string::npos);
  EXPECT_NE(error_of("[controller]\nmode = \"fast\"\n").find("one of: disabled, ff, ff_acc, full"), std::string::npos);
  EXPECT_NE(error_of("[estimator]\nmeasurements = [\"x_r\", \"x_q\"]\n").find("'x_q' is not allowed"),
            std::string::npos);
  // TOML syntax errors come from toml++, with the file and line.
  EXPECT_NE(error_of("[robot]\nmass_kg\n").find("test.toml:2: Error while parsing key-value pair: expected '='"),
            std::string::npos);
  EXPECT_NE(error_of("[robot]\nmass_kg = 1\nmass_kg = 2\n").find("test.toml:3: "), std::string::npos);
  EXPECT_NE(error_of("[robot]\nmass_kg = 1\nmass_kg = 2\n").find("cannot redefine existing integer 'mass_kg'"),
            std::string::npos);
  EXPECT_NE(error_of("[robot]\nmass_kg = 1\n[robot]\n").find("cannot redefine existing table 'robot'"),
            std::string::npos);
  EXPECT_NE(error_of("[robot\n").find("test.toml:1: Error while parsing table header"), std::string::npos);
  EXPECT_NE(error_of("[controller]\nmode = ff\n").find("strings need double quotes"), std::string::npos);
  EXPECT_NE(error_of("[human_force]\namplitudes_n = [1, 2\n").find("end-of-file"), std::string::npos);
  // What lucid's configs never use is refused by name, with its line.
  EXPECT_NE(error_of("[robot]\nmass_kg = 2021-01-01\n").find("test.toml:2: 'robot.mass_kg' is a date or time"),
            std::string::npos);
  EXPECT_NE(error_of("[robot.arm]\nmass_kg = 1\n").find("[robot.arm] is a table in a table"), std::string::npos);
  EXPECT_NE(error_of("[robot]\nmass_kg = {a = 1}\n").find("test.toml:2: [robot.mass_kg] is a table in a table"),
            std::string::npos);
  EXPECT_NE(error_of("mass_kg = 2021-01-01T00:00:00\n").find("test.toml:1: 'mass_kg' is a date or time"),
            std::string::npos);
  EXPECT_NE(error_of("[human_force]\namplitudes_n = [[1], [2]]\n").find("holds an array in its array"),
            std::string::npos);
  EXPECT_NE(error_of("robot = {mass_kg = 3.5}\n").find("test.toml:1: 'robot' is an inline table"), std::string::npos);
  // Of two errors, the one on the earlier line (toml++ walks keys in sorted order).
  EXPECT_NE(error_of("[robot]\nz_key = 2021-01-01\na_key = 2021-01-01\n").find("test.toml:2: 'robot.z_key'"),
            std::string::npos);
}

TEST(Config, CrossFieldValidation) {
  SystemConfig c;
  c.human_force.amplitudes_n = {1.0};
  EXPECT_THROW(validate(c), ConfigError);
  SystemConfig d;
  d.sensors.imu_rate_hz = 6000.0;
  try {
    validate(d);
    FAIL() << "IMU faster than the loop accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("sensors.imu_rate_hz"), std::string::npos);
  }
}

TEST(Config, CommandLineOverridesFileInOrder) {
  SystemConfig c;
  CLI::App app;
  CliConfig cli(app, c, all_sections());
  const std::string path = ::testing::TempDir() + "/lucid_override.toml";
  {
    std::ofstream f(path);
    f << "[robot]\nmass_kg = 30.0\n[coupling]\nstiffness_n_per_m = 5000.0\n";
  }
  std::vector<std::string> args = {"--human_force.amplitudes_n",
                                   "[4, 5]",
                                   "--human_force.frequencies_hz",
                                   "1,2",
                                   "--human_force.phases_rad",
                                   "0,0",
                                   "--robot.mass_kg",
                                   "12.5",
                                   "--config",
                                   path};
  std::reverse(args.begin(), args.end());  // CLI11 takes them in reverse
  app.parse(args);
  cli.resolve();
  EXPECT_DOUBLE_EQ(c.robot.mass_kg, 12.5);               // command line beats the file
  EXPECT_DOUBLE_EQ(c.coupling.stiffness_n_per_m, 5000);  // file beats the default
  EXPECT_EQ(c.human_force.amplitudes_n, (std::vector<double>{4, 5}));
  EXPECT_EQ(cli.files_used(), std::vector<std::string>{path});
}

TEST(Config, CommandLineValueIsValidated) {
  SystemConfig c;
  CLI::App app;
  CliConfig cli(app, c, all_sections());
  std::vector<std::string> args = {"-5", "--coupling.stiffness_n_per_m"};
  app.parse(args);
  try {
    cli.resolve();
    FAIL() << "negative stiffness accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("--coupling.stiffness_n_per_m"), std::string::npos) << e.what();
  }
}

TEST(Config, MissingFileIsAnError) {
  SystemConfig c;
  ConfigSchema s(c);
  EXPECT_THROW(s.apply_file("/nonexistent/lucid.toml"), ConfigError);
}

std::string file_error_of(const std::string& path) {
  SystemConfig c;
  ConfigSchema s(c);
  try {
    s.apply_file(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Config, OnlyARegularFileIsAConfigFile) {
  // These gave the defaults without a word (or, /dev/zero, never returned).
  const std::string dir = ::testing::TempDir();
  EXPECT_NE(file_error_of(dir).find("config file '" + dir + "' is a directory"), std::string::npos)
      << file_error_of(dir);
  EXPECT_NE(file_error_of("/dev/null").find("config file '/dev/null' is a character device (allowed: a regular TOML"),
            std::string::npos)
      << file_error_of("/dev/null");
  EXPECT_NE(file_error_of("/dev/zero").find("config file '/dev/zero' is a character device"), std::string::npos)
      << file_error_of("/dev/zero");
  // /proc/self/mem is a "regular file" whose reads fail.
  EXPECT_NE(file_error_of("/proc/self/mem").find("cannot read config file '/proc/self/mem': Input/output error"),
            std::string::npos)
      << file_error_of("/proc/self/mem");
  // An empty regular file is a valid (empty) configuration.
  const std::string empty = dir + "/lucid_empty.toml";
  std::ofstream(empty).close();
  EXPECT_EQ(file_error_of(empty), "(no error)");
}

TEST(Config, AConfigFileOverTheSizeCapIsAnError) {
  const std::string big = ::testing::TempDir() + "/lucid_big.toml";
  {
    std::ofstream f(big);
    const std::string comment = "# " + std::string(1021, 'x') + "\n";  // 1 KiB a line
    for (std::size_t i = 0; i <= kMaxConfigBytes / comment.size(); ++i) f << comment;
  }
  const std::string e = file_error_of(big);
  EXPECT_NE(e.find("config file '" + big + "' is 1049600 bytes (allowed: a regular TOML file of at most 1 MiB)"),
            std::string::npos)
      << e;
}

TEST(Config, AValueOfTheWrongTypeNamesLineKeyValueAndType) {
  // A string or an array where a number is expected loaded as the number.
  std::string e = error_of("[robot]\nmass_kg = \"3\"\n");
  EXPECT_NE(e.find("test.toml:2: robot.mass_kg: \"3\" is a string, not a number (allowed: [0.01, 1000] kg)"),
            std::string::npos)
      << e;
  e = error_of("[robot]\n\nmass_kg = [3.0]\n");
  EXPECT_NE(e.find("test.toml:3: robot.mass_kg: [3.0] is an array, not a number (allowed: [0.01, 1000] kg)"),
            std::string::npos)
      << e;
  e = error_of("[plant_sim]\nseed = \"7\"\n");
  EXPECT_NE(e.find("test.toml:2: plant_sim.seed: \"7\" is a string, not an integer"), std::string::npos) << e;
  // ... and a number where a string, an array or a boolean is expected.
  e = error_of("[coupling]\nspring = 3\n");
  EXPECT_NE(e.find("test.toml:2: coupling.spring: 3 is a number, not a \"string\" in double quotes (allowed: one of: "
                   "linear, cubic, quintic, log)"),
            std::string::npos)
      << e;
  e = error_of("[human_force]\namplitudes_n = 3\n");
  EXPECT_NE(e.find("test.toml:2: human_force.amplitudes_n: 3 is a number, not an array of numbers"), std::string::npos)
      << e;
  e = error_of("[estimator]\nmeasurements = [\"x_r\", 3]\n");
  EXPECT_NE(e.find("estimator.measurements: [\"x_r\", 3] is an array with an element of another type, not an array "
                   "of \"strings\""),
            std::string::npos)
      << e;
  e = error_of("[sensors]\nload_cell_fitted = 1\n");
  EXPECT_NE(e.find("test.toml:2: sensors.load_cell_fitted: 1 is a number, not a boolean"), std::string::npos) << e;
  e = error_of("[sensors]\nload_cell_fitted = \"true\"\n");
  EXPECT_NE(e.find("\"true\" is a string, not a boolean"), std::string::npos) << e;
}

TEST(Config, NoMeasurementsIsAnErrorForEveryProcess) {
  SystemConfig c;
  ConfigSchema s(c);
  s.apply_text("[estimator]\nmeasurements = []\n", "test.toml");  // the key alone is fine ...
  try {
    validate(c);  // ... the system is not (every process validates)
    FAIL() << "estimator.measurements = [] accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("estimator.measurements = []: the estimator needs at least one measurement"),
              std::string::npos)
        << e.what();
  }
}

TEST(Config, ALeadingByteOrderMarkIsSkipped) {
  SystemConfig c;
  ConfigSchema s(c);
  s.apply_text("\xEF\xBB\xBF[robot]\nmass_kg = 3.5\n", "bom.toml");
  EXPECT_EQ(c.robot.mass_kg, 3.5);
  // Elsewhere it is an error that shows the invisible character.
  const std::string e = error_of("[robot]\n\xEF\xBB\xBFmass_kg = 3.5\n");
  EXPECT_NE(e.find("test.toml:2: "), std::string::npos) << e;
  EXPECT_NE(e.find("\\uFEFF"), std::string::npos) << e;
}

}  // namespace
}  // namespace lucid
