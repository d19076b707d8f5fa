// SPDX-License-Identifier: MIT
// The sweep engine (parallel, resumable, rows in case order) with cases whose results are
// known, and `lucid sweep` end to end: a parameter grid, bad parameters, resuming.
#include "lucid/tools/sweep.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <fstream>
#include <sstream>

#include "lucid/config/config.hpp"
#include "testing/process.hpp"

namespace lucid::tools {
namespace {

SweepSpec squares(int n, std::atomic<int>& calls) {
  SweepSpec spec;
  spec.label_columns = {"x", "note"};
  spec.metric_columns = {"x_squared", "half"};
  for (int i = 0; i < n; ++i) {
    spec.cases.push_back(
        {"x=" + std::to_string(i), {std::to_string(i), i == 3 ? "a, \"quoted\" note" : "-"}, [i, &calls] {
           ++calls;
           if (i == 5) throw std::runtime_error("case five fails");
           return std::vector<double>{static_cast<double>(i * i), 0.5 * i};
         }});
  }
  return spec;
}

std::vector<std::string> lines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> out;
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TEST(Sweep, RunsEveryCaseOnceResumesAndKeepsCaseOrder) {
  const std::string csv = ::testing::TempDir() + "/sweep_engine.csv";
  std::remove(csv.c_str());
  std::atomic<int> calls{0};
  const SweepSpec spec = squares(12, calls);
  std::size_t last_done = 0;
  const SweepOutcome first = run_sweep(spec, csv, 3, false, [&](std::size_t done, std::size_t total, double) {
    EXPECT_EQ(total, 12U);
    EXPECT_GE(done, last_done);
    last_done = done;
  });
  EXPECT_EQ(last_done, 12U);
  EXPECT_EQ(calls.load(), 12);
  EXPECT_EQ(first.ran, 11U);
  ASSERT_EQ(first.failures.size(), 1U);
  EXPECT_EQ(first.failures[0], "x=5: case five fails");
  auto l = lines(csv);
  ASSERT_EQ(l.size(), 12U);  // header + 11 rows, the failed case not written
  EXPECT_EQ(l[0], "case,x,note,x_squared,half");
  EXPECT_EQ(l[1], "x=0,0,-,0,0");
  EXPECT_EQ(l[4], "x=3,3,\"a, \"\"quoted\"\" note\",9,1.5");
  EXPECT_EQ(l[11], "x=11,11,-,121,5.5");
  // Resume: only the failed case runs again.
  calls = 0;
  const SweepOutcome second = run_sweep(spec, csv, 2, false, {});
  EXPECT_EQ(calls.load(), 1);
  EXPECT_EQ(second.resumed, 11U);
  EXPECT_EQ(second.rows.at("x=3").labels[1], "a, \"quoted\" note");  // read back through the quoting
  EXPECT_EQ(second.rows.at("x=7").metrics[0], 49.0);
  // A sweep killed while writing: the cut last line is dropped and that case reruns.
  {
    std::ofstream out(csv, std::ios::app);
    out << "x=12,12,-,14";  // no newline: cut
  }
  calls = 0;
  (void)run_sweep(spec, csv, 2, false, {});
  EXPECT_EQ(calls.load(), 1);  // only x=5 again
  EXPECT_EQ(lines(csv).size(), 12U);
  // Markdown in case order.
  const std::string md = sweep_markdown(spec, second);
  EXPECT_LT(md.find("| 2 | - | 4 | 1 |"), md.find("| 10 | - | 100 | 5 |"));
  // Another sweep's file is refused.
  SweepSpec other = spec;
  other.metric_columns = {"x_cubed", "half"};
  EXPECT_THROW((void)run_sweep(other, csv, 1, false, {}), ConfigError);
  calls = 0;
  (void)run_sweep(spec, csv, 2, true, {});  // --fresh
  EXPECT_EQ(calls.load(), 12);
}

TEST(SweepCli, AParameterGridRunsResumesAndRefusesBadValues) {
  const std::string dir = ::testing::TempDir() + "/sweep_cli";
  testing::ChildProcess p(LUCID_EXE,
                          {"sweep", "--param", "robot.mass_kg=5,7", "--param", "controller.kp_force=0:8:3", "--fresh",
                           "--no-plot", "--plant_sim.duration_s", "1", "-o", dir},
                          ::testing::TempDir() + "/sweep_cli.out");
  ASSERT_EQ(p.wait(120.0), 0) << p.output();
  EXPECT_NE(p.output().find("6 cases (0 resumed"), std::string::npos) << p.output();
  const auto l = lines(dir + "/sweep.csv");
  ASSERT_EQ(l.size(), 7U);
  EXPECT_EQ(l[0].rfind("case,robot.mass_kg,controller.kp_force,transparency_ratio,", 0), 0U) << l[0];
  EXPECT_EQ(l[1].rfind("robot.mass_kg=5;controller.kp_force=0,5,0,", 0), 0U) << l[1];
  EXPECT_EQ(l[6].rfind("robot.mass_kg=7;controller.kp_force=8,7,8,", 0), 0U) << l[6];
  // Force feedback makes the robot more transparent: K_pf 8 beats K_pf 0.
  const auto ratio = [&](std::size_t row) {
    std::stringstream cells(l[row]);
    std::string cell;
    for (int i = 0; i < 4; ++i) std::getline(cells, cell, ',');  // case, mass, gain, ratio
    return std::stod(cell);
  };
  EXPECT_LT(ratio(3), ratio(1));
  testing::ChildProcess again(LUCID_EXE,
                              {"sweep", "--param", "robot.mass_kg=5,7", "--param", "controller.kp_force=0:8:3",
                               "--no-plot", "--plant_sim.duration_s", "1", "-o", dir},
                              ::testing::TempDir() + "/sweep_cli2.out");
  ASSERT_EQ(again.wait(60.0), 0) << again.output();
  EXPECT_NE(again.output().find("6 cases (6 resumed"), std::string::npos) << again.output();
  testing::ChildProcess other(LUCID_EXE, {"sweep", "--param", "robot.mass_kg=6", "--no-plot", "-o", dir},
                              ::testing::TempDir() + "/sweep_cli3.out");
  EXPECT_EQ(other.wait(60.0), 2);
  EXPECT_NE(other.output().find("holds another sweep"), std::string::npos) << other.output();
  testing::ChildProcess bad(LUCID_EXE, {"sweep", "--param", "robot.mass_kg=5,-1", "--no-plot", "-o", dir + "_bad"},
                            ::testing::TempDir() + "/sweep_cli4.out");
  EXPECT_EQ(bad.wait(60.0), 2);
  EXPECT_NE(bad.output().find("robot.mass_kg"), std::string::npos) << bad.output();
  EXPECT_NE(bad.output().find("-1"), std::string::npos) << bad.output();
  testing::ChildProcess unknown(LUCID_EXE, {"sweep", "--param", "robot.nope=1", "--no-plot", "-o", dir + "_bad"},
                                ::testing::TempDir() + "/sweep_cli5.out");
  EXPECT_EQ(unknown.wait(60.0), 2);
  EXPECT_NE(unknown.output().find("unknown config key 'robot.nope'"), std::string::npos) << unknown.output();
}

TEST(SweepCli, TheThesisStudyMeetsItsGoal) {
  const std::string dir = ::testing::TempDir() + "/sweep_thesis";
  testing::ChildProcess p(
      LUCID_EXE, {"sweep", "--study", "thesis", "--fresh", "--no-plot", "--plant_sim.duration_s", "4", "-o", dir},
      ::testing::TempDir() + "/sweep_thesis.out");
  ASSERT_EQ(p.wait(300.0), 0) << p.output();
  EXPECT_EQ(lines(dir + "/sweep.csv").size(), 81U);  // 16 conditions x 5 models
  EXPECT_NE(p.output().find("every robust model under 5 %: met"), std::string::npos) << p.output();
}

}  // namespace
}  // namespace lucid::tools
