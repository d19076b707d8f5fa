// SPDX-License-Identifier: MIT
// lucid-node --estimator --controller over LCM (a UDP port per test): in lockstep it gives the
// in-process closed loop's numbers exactly, as the separate processes do (lcm_lockstep_test),
// every estimate reaches the controller in process and also goes out on the network (its copy
// comes back and is dropped); in real time it closes the loop, and a second estimator on the
// network is still a conflict; a composition of nothing, or a CPU it may not run on, is refused
// naming what is allowed.
#include <gtest/gtest.h>

#include <lucid/controller_status_t.hpp>
#include <regex>
#include <string>
#include <vector>

#include "lucid/config/config.hpp"
#include "lucid/tools/closed_loop.hpp"
#include "testing/process.hpp"

namespace lucid {
namespace {

using testing::ChildProcess;

struct InProcess {
  double delivered = -1.0;
  double echoes = -1.0;
};

/// The node's last words: "in process: N estimates delivered, M network echoes dropped".
InProcess in_process_counts(const std::string& log) {
  std::smatch m;
  static const std::regex line(R"(in process: (\d+) estimates delivered, (\d+) network echoes dropped)");
  if (!std::regex_search(log, m, line)) return {};
  return {std::stod(m[1]), std::stod(m[2])};
}

TEST(ComposedNodeProcess, InLockstepItGivesTheInProcessNumbersAndEveryEstimateTakesNoHop) {
  constexpr double kSeconds = 2.0;
  const std::string dir = ::testing::TempDir();
  const std::string url = testing::lcm_url_for_port(17655);
  const std::string summary = dir + "/lucid_composed_lockstep.json";
  const std::vector<std::string> common = {"--lcm-url",
                                           url,
                                           "--controller.mode",
                                           "full",
                                           "--controller.autostart",
                                           "true",
                                           "--controller.max_sample_age_s",
                                           "0",
                                           "--controller.estimate_wait_s",
                                           "0.25"};
  std::vector<std::string> node_args = {"--estimator", "--controller", "--log-level", "info"};
  node_args.insert(node_args.end(), common.begin(), common.end());
  ChildProcess node(LUCID_NODE_EXE, node_args, dir + "/lucid_composed_lockstep_node.log");
  std::vector<std::string> plant_args = common;
  plant_args.insert(plant_args.end(),
                    {"--log-level", "warn", "--clock", "lockstep", "--duration", std::to_string(kSeconds), "--summary",
                     summary, "--plant_sim.startup_timeout_s", "30"});
  ChildProcess plant(LUCID_PLANT_SIM_EXE, plant_args, dir + "/lucid_composed_lockstep_plant.log");
  ASSERT_EQ(plant.wait(120.0), 0) << plant.output();
  EXPECT_EQ(node.stop(10.0), 0) << node.output();
  const std::string s = testing::read_file(summary);
  EXPECT_EQ(testing::json_number(s, "ticks"), kSeconds * 5000);
  EXPECT_EQ(testing::json_number(s, "estimates_missing"), 0);
  EXPECT_EQ(testing::json_number(s, "command_seq_gaps"), 0);
  EXPECT_EQ(testing::json_number(s, "lockstep_timeouts"), 0);
  EXPECT_EQ(testing::json_number(s, "watchdog_zero_ticks"), 0);
  SystemConfig c;
  c.plant_sim.duration_s = kSeconds;
  c.controller.mode = "full";
  const auto reference = tools::run_closed_loop(c);
  EXPECT_NEAR(testing::json_number(s, "rms_f_i_n"), reference.rms_f_i_n, 1e-8 * reference.rms_f_i_n);
  EXPECT_NEAR(testing::json_number(s, "estimate_rmse_n"), reference.estimate_rmse_n, 1e-8 * reference.estimate_rmse_n);
  // Every estimate was handed over in process; its network copy (what loggers and lcm-spy get)
  // came back and was dropped, not delivered twice.
  const InProcess n = in_process_counts(node.output());
  EXPECT_GE(n.delivered, kSeconds * 5000) << node.output();
  EXPECT_GE(n.echoes, 0.99 * n.delivered) << node.output();
  EXPECT_LE(n.echoes, n.delivered) << node.output();
}

TEST(ComposedNodeProcess, InRealTimeItClosesTheLoop) {
  constexpr double kSeconds = 3.0;
  const std::string dir = ::testing::TempDir();
  const std::string url = testing::lcm_url_for_port(17656);
  const std::string plant_summary = dir + "/lucid_composed_rt_plant.json";
  const std::string node_summary = dir + "/lucid_composed_rt_node.json";
  // What scripts/sim sets for a real-time simulation.
  const std::vector<std::string> common = {"--lcm-url",
                                           url,
                                           "--controller.autostart",
                                           "true",
                                           "--controller.max_sample_age_s",
                                           "0",
                                           "--controller.max_estimate_age_ticks",
                                           "50",
                                           "--controller.recover_after_s",
                                           "0.05"};
  std::vector<std::string> node_args = {"--estimator", "--controller", "--summary", node_summary};
  node_args.insert(node_args.end(), common.begin(), common.end());
  ChildProcess node(LUCID_NODE_EXE, node_args, dir + "/lucid_composed_rt_node.log");
  std::vector<std::string> plant_args = common;
  plant_args.insert(plant_args.end(), {"--clock", "realtime", "--duration", std::to_string(kSeconds), "--summary",
                                       plant_summary, "--plant_sim.startup_timeout_s", "30"});
  ChildProcess plant(LUCID_PLANT_SIM_EXE, plant_args, dir + "/lucid_composed_rt_plant.log");
  ASSERT_EQ(plant.wait(60.0), 0) << plant.output();
  EXPECT_EQ(node.stop(10.0), 0) << node.output();
  const std::string p = testing::read_file(plant_summary);
  const std::string ctl = testing::read_file(node_summary);
  const double ticks = testing::json_number(p, "ticks");
  EXPECT_GT(ticks, 0.9 * kSeconds * 5000) << p;
  // Bounds for a shared, loaded CI machine; scripts/bench loop measures the real figures.
  EXPECT_GT(testing::json_number(p, "commands_received"), 0.5 * ticks) << p;
  EXPECT_LT(testing::json_number(p, "watchdog_zero_ticks"), 0.3 * ticks) << p;
  EXPECT_GT(testing::json_number(ctl, "commands"), 0.5 * ticks) << ctl;
  EXPECT_LT(testing::json_number(ctl, "latency_us_p50"), 20000.0) << ctl;
  EXPECT_GE(in_process_counts(node.output()).delivered, 0.5 * ticks) << node.output();
}

TEST(ComposedNodeProcess, ASecondEstimatorOnTheNetworkIsStillAConflict) {
  // The in-process estimates do not hide another publisher's: a lucid-estimator started beside
  // lucid-node on the same channels faults the controller (docs/SAFETY.md, conflicts).
  constexpr double kSeconds = 3.0;
  const std::string dir = ::testing::TempDir();
  const std::string url = testing::lcm_url_for_port(17662);
  const std::string node_summary = dir + "/lucid_composed_conflict_node.json";
  const std::vector<std::string> common = {
      "--lcm-url", url, "--controller.autostart", "true", "--controller.max_sample_age_s", "0"};
  std::vector<std::string> node_args = {"--estimator", "--controller", "--summary", node_summary};
  node_args.insert(node_args.end(), common.begin(), common.end());
  ChildProcess node(LUCID_NODE_EXE, node_args, dir + "/lucid_composed_conflict_node.log");
  ChildProcess second(LUCID_ESTIMATOR_EXE, common, dir + "/lucid_composed_conflict_estimator.log");
  std::vector<std::string> plant_args = common;
  plant_args.insert(plant_args.end(), {"--clock", "realtime", "--duration", std::to_string(kSeconds),
                                       "--plant_sim.startup_timeout_s", "30"});
  ChildProcess plant(LUCID_PLANT_SIM_EXE, plant_args, dir + "/lucid_composed_conflict_plant.log");
  ASSERT_EQ(plant.wait(60.0), 0) << plant.output();
  EXPECT_EQ(second.stop(10.0), 0) << second.output();
  EXPECT_EQ(node.stop(10.0), 0) << node.output();
  const std::string ctl = testing::read_file(node_summary);
  EXPECT_GT(testing::json_number(ctl, "stream_conflicts"), 0.0) << ctl;
  const auto faults = static_cast<int>(testing::json_number(ctl, "faults"));
  EXPECT_NE(faults & controller_status_t::FAULT_STREAM_CONFLICT, 0) << ctl;
}

TEST(ComposedNodeProcess, NothingToRunOrAForbiddenCpuIsAConfigurationError) {
  const std::string dir = ::testing::TempDir();
  const std::string url = testing::lcm_url_for_port(17657);
  ChildProcess none(LUCID_NODE_EXE, {"--lcm-url", url}, dir + "/lucid_composed_none.log");
  EXPECT_EQ(none.wait(20.0), 2);
  EXPECT_NE(none.output().find("nothing to run (give --estimator, --controller or both)"), std::string::npos)
      << none.output();
  ChildProcess cpu(LUCID_NODE_EXE, {"--lcm-url", url, "--estimator", "--cpu", "1023"}, dir + "/lucid_composed_cpu.log");
  EXPECT_EQ(cpu.wait(20.0), 2);
  EXPECT_NE(cpu.output().find("--cpu 1023: this process may not run there (allowed: "), std::string::npos)
      << cpu.output();
}

}  // namespace
}  // namespace lucid
