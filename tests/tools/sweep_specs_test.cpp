// SPDX-License-Identifier: MIT
// The sweep's case lists without running them: --param parsing, the grid, the thesis study's
// cases and how its rows become sensitivity results.
#include "lucid/tools/sweep_specs.hpp"

#include "lucid/tools/sweep.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

namespace lucid::tools {
namespace {

std::string error_of(const std::string& p) {
  SystemConfig c;
  const ConfigSchema schema(c);
  try {
    (void)parse_param(p, schema);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(SweepSpecs, ParamListsAndRangesParseAndBadSpecsNameTheProblem) {
  SystemConfig c;
  const ConfigSchema schema(c);
  EXPECT_EQ(parse_param("robot.mass_kg=5,7.5", schema).second, (std::vector<std::string>{"5", "7.5"}));
  const auto range = parse_param("robot.mass_kg=0:1:3", schema);
  EXPECT_EQ(range.first, "robot.mass_kg");
  EXPECT_EQ(range.second, (std::vector<std::string>{"0", "0.5", "1"}));
  EXPECT_NE(error_of("robot.mass_kg").find("expected KEY=V1,V2,... or KEY=START:STOP:N"), std::string::npos);
  EXPECT_NE(error_of("robot.mass_kg=").find("expected KEY=V1"), std::string::npos);
  EXPECT_NE(error_of("robot.mas_kg=1").find("unknown config key 'robot.mas_kg'"), std::string::npos);
  EXPECT_NE(error_of("robot.mass_kg=1,,2").find("an empty value"), std::string::npos);
  EXPECT_NE(error_of("robot.mass_kg=0:1:1").find("2 <= N <= 10000"), std::string::npos);
}

TEST(SweepSpecs, TheGridVariesTheFirstKeyFastestAndChecksEveryValueBeforeAnyRun) {
  const SweepSpec s = param_spec(SystemConfig{}, {"robot.mass_kg=5,7", "controller.kp_force=1,2,4"});
  EXPECT_EQ(s.label_columns, (std::vector<std::string>{"robot.mass_kg", "controller.kp_force"}));
  ASSERT_EQ(s.cases.size(), 6U);
  EXPECT_EQ(s.cases[0].id, "robot.mass_kg=5;controller.kp_force=1");
  EXPECT_EQ(s.cases[1].id, "robot.mass_kg=7;controller.kp_force=1");
  EXPECT_EQ(s.cases[5].labels, (std::vector<std::string>{"7", "4"}));
  EXPECT_EQ(s.metric_columns.front(), "transparency_ratio");
  EXPECT_THROW((void)param_spec(SystemConfig{}, {"robot.mass_kg=5,-1"}), ConfigError);  // out of range
}

TEST(SweepSpecs, TheThesisStudyIsEveryConditionTimesEveryModelAndItsRowsMapBack) {
  const SweepSpec s = thesis_spec(SystemConfig{}, 1.0);
  const std::size_t conditions = thesis_conditions().size(), models = sensitivity_models().size();
  ASSERT_EQ(s.cases.size(), conditions * models);
  EXPECT_EQ(s.cases[1].labels[1], thesis_conditions()[0].name);  // conditions outer, models inner
  EXPECT_EQ(s.cases[1].labels[2], sensitivity_models()[1].name);
  SweepOutcome out;
  for (std::size_t i = 0; i < s.cases.size(); ++i) {
    out.rows[s.cases[i].id] = {s.cases[i].labels, {static_cast<double>(i), 20.0, 5.0 * static_cast<double>(i)}};
  }
  const auto r = thesis_results(s, out);
  ASSERT_EQ(r.size(), s.cases.size());
  EXPECT_EQ(r[3].rmse_n, 3.0);
  EXPECT_EQ(r[3].rms_f_h_n, 20.0);
  EXPECT_EQ(r[3].percent, 15.0);
}

}  // namespace
}  // namespace lucid::tools

namespace lucid::tools {
namespace {

TEST(SweepDir, ADirectoryBelongsToOneSweepUnlessFresh) {
  const std::string dir = ::testing::TempDir() + "/sweep_dir_test";
  std::filesystem::remove_all(dir);
  SweepSpec a;
  a.cases = {{"m=1", {}, {}}, {"m=2", {}, {}}};
  SweepSpec b = a;
  b.cases.pop_back();
  claim_sweep_dir(dir, a, false);
  EXPECT_TRUE(std::filesystem::is_regular_file(dir + "/cases.txt"));
  claim_sweep_dir(dir, a, false);  // the same sweep resumes
  try {
    claim_sweep_dir(dir, b, false);
    FAIL() << "another sweep was let into the directory";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("holds another sweep"), std::string::npos) << e.what();
  }
  claim_sweep_dir(dir, b, true);  // --fresh takes it over
  claim_sweep_dir(dir, b, false);
  std::filesystem::remove(dir + "/cases.txt");
  std::filesystem::create_directory(dir + "/cases.txt");
  EXPECT_THROW(claim_sweep_dir(dir, b, false), ConfigError);
}

}  // namespace
}  // namespace lucid::tools
