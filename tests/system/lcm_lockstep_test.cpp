// SPDX-License-Identifier: MIT
// The three real processes in lockstep over LCM (a UDP port per test): the loop closes with
// nothing lost, is transparent, and gives exactly the numbers of the in-process closed loop,
// which shares the cores but none of the process, LCM or retry code.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <thread>
#include <utility>

#include "lucid/config/config.hpp"
#include "lucid/tools/closed_loop.hpp"
#include "lucid/tools/csv.hpp"
#include "testing/process.hpp"
#include "testing/request_key.hpp"

namespace lucid {
namespace {

using testing::ChildProcess;

struct RunOutput {
  std::string summary;
  std::string plant_log;
  int plant_rc;
  int estimator_rc;
  int controller_rc;
};

// What scripts/sim sets for a lockstep simulation (autostart, no wall-clock ages).
const std::vector<std::string> kSimControllerArgs = {
    "--controller.autostart", "true", "--controller.max_sample_age_s", "0", "--controller.estimate_wait_s", "0.25"};

RunOutput run_lockstep(int port, const std::string& mode, double duration_s, const std::string& tag,
                       const std::string& prefix = "", const std::vector<std::string>& extra = {}) {
  const std::string dir = ::testing::TempDir();
  const std::string url = testing::lcm_url_for_port(port);
  const std::string summary = dir + "/lucid_" + tag + "_summary.json";
  std::remove(summary.c_str());
  std::vector<std::string> common = {"--lcm-url", url, "--controller.mode", mode, "--log-level", "warn"};
  common.insert(common.end(), kSimControllerArgs.begin(), kSimControllerArgs.end());
  if (!prefix.empty()) common.insert(common.end(), {"--channel-prefix", prefix});
  common.insert(common.end(), extra.begin(), extra.end());
  ChildProcess estimator(LUCID_ESTIMATOR_EXE, common, dir + "/lucid_" + tag + "_estimator.log");
  ChildProcess controller(LUCID_CONTROLLER_EXE, common, dir + "/lucid_" + tag + "_controller.log");
  std::vector<std::string> plant_args = common;
  plant_args.insert(plant_args.end(), {"--clock", "lockstep", "--duration", std::to_string(duration_s), "--summary",
                                       summary, "--plant_sim.startup_timeout_s", "30"});
  ChildProcess plant(LUCID_PLANT_SIM_EXE, plant_args, dir + "/lucid_" + tag + "_plant.log");
  RunOutput out;
  out.plant_rc = plant.wait(120.0);
  out.estimator_rc = estimator.stop(10.0);
  out.controller_rc = controller.stop(10.0);
  out.summary = testing::read_file(summary);
  out.plant_log = plant.output();
  return out;
}

TEST(LcmLockstep, ThreeProcessesCloseTheLoopTransparentlyAndLoseNothing) {
  constexpr double kSeconds = 3.0;
  const auto passive = run_lockstep(17401, "disabled", kSeconds, "passive");
  const auto full = run_lockstep(17402, "full", kSeconds, "full");
  for (const auto* r : {&passive, &full}) {
    ASSERT_EQ(r->plant_rc, 0) << r->plant_log;
    EXPECT_EQ(r->estimator_rc, 0);
    EXPECT_EQ(r->controller_rc, 0);
    ASSERT_FALSE(r->summary.empty()) << r->plant_log;
    EXPECT_EQ(testing::json_number(r->summary, "ticks"), kSeconds * 5000);
    EXPECT_EQ(testing::json_number(r->summary, "estimates_missing"), 0);
    EXPECT_EQ(testing::json_number(r->summary, "command_seq_gaps"), 0);
    EXPECT_EQ(testing::json_number(r->summary, "lockstep_timeouts"), 0);
    EXPECT_EQ(testing::json_number(r->summary, "watchdog_zero_ticks"), 0);
  }
  const double ratio =
      testing::json_number(full.summary, "rms_f_i_n") / testing::json_number(passive.summary, "rms_f_i_n");
  EXPECT_LT(ratio, 0.006);  // 0.0037 in the README's lockstep demo; a regression shows here
  EXPECT_LT(testing::json_number(full.summary, "estimate_rmse_n"), 0.2);  // documented bound

  // Same numbers as the in-process loop: the LCM layer changes nothing.
  SystemConfig c;
  c.plant_sim.duration_s = kSeconds;
  c.controller.mode = "full";
  const auto in_process = tools::run_closed_loop(c);
  EXPECT_NEAR(testing::json_number(full.summary, "rms_f_i_n"), in_process.rms_f_i_n, 1e-8 * in_process.rms_f_i_n);
  EXPECT_NEAR(testing::json_number(full.summary, "estimate_rmse_n"), in_process.estimate_rmse_n,
              1e-8 * in_process.estimate_rmse_n);
}

TEST(LcmLockstep, SameSeedGivesIdenticalNumbersAndPrefixesSeparateProcessSets) {
  // Two runs with one seed, the second on prefixed channels (only a process set that honours
  // --channel-prefix everywhere can close its loop): the physics numbers are identical.
  const auto a = run_lockstep(17405, "full", 1.0, "det_a");
  const auto b = run_lockstep(17406, "full", 1.0, "det_b", "BENCH2_");
  ASSERT_EQ(a.plant_rc, 0) << a.plant_log;
  ASSERT_EQ(b.plant_rc, 0) << b.plant_log;
  for (const char* key : {"ticks", "rms_f_i_n", "max_abs_f_i_n", "estimate_rmse_n", "estimate_max_abs_error_n",
                          "commands_received", "estimates_matched"}) {
    EXPECT_EQ(testing::json_number(a.summary, key), testing::json_number(b.summary, key)) << key;
  }
  EXPECT_GT(testing::json_number(a.summary, "estimates_matched"), 4999);
}

TEST(LcmLockstep, AttachmentAgnosticEstimatorClosesTheLoopWithoutAStrapModel) {
  // The live estimator selects the model by config; the agnostic model knows only the robot.
  const std::vector<std::string> agnostic = {"--estimator.model", "agnostic", "--controller.signal_source", "sensor"};
  const auto passive = run_lockstep(17407, "disabled", 2.0, "agn_passive", "", agnostic);
  const auto full = run_lockstep(17408, "full", 2.0, "agn_full", "", agnostic);
  ASSERT_EQ(full.plant_rc, 0) << full.plant_log;
  ASSERT_EQ(passive.plant_rc, 0) << passive.plant_log;
  EXPECT_EQ(testing::json_number(full.summary, "estimates_missing"), 0);
  const double ratio =
      testing::json_number(full.summary, "rms_f_i_n") / testing::json_number(passive.summary, "rms_f_i_n");
  EXPECT_LT(ratio, 0.1);
  EXPECT_LT(testing::json_number(full.summary, "estimate_rmse_n"), 1.5);
}

TEST(LcmLockstep, ACalibrationFromOneSessionCarriesTheLiveEstimatorThroughAnother) {
  // Issue 12, point 5: `lucid calibrate` on a simulated session A; the TOML it writes loads into
  // lucid-estimator, which then runs session B over LCM: both encoders homed elsewhere, the
  // strap re-donned 30 % softer, another seed. The reference is the same calibration run offline
  // by `lucid estimate` over a recording of session B (a path that shares only the core).
  const std::string dir = ::testing::TempDir();
  const std::vector<std::string> bench = {"--controller.mode",          "ff", "--actuator.bandwidth_hz", "5",
                                          "--robot.coulomb_friction_n", "3"};
  const std::vector<std::string> session_b = {"--plant_sim.seed",
                                              "2",
                                              "--sensors.robot_position_offset_m",
                                              "0.03",
                                              "--sensors.human_position_offset_m",
                                              "-0.05",
                                              "--coupling.stiffness_n_per_m",
                                              "7000"};
  const auto lucid = [&](std::vector<std::string> args, const std::string& tag) {
    ChildProcess p(LUCID_EXE, args, dir + "/carry_" + tag + ".log");
    const int rc = p.wait(120.0);
    return std::make_pair(rc, p.output());
  };
  std::vector<std::string> a = {"simulate", "-o", dir + "/carry_a.csv", "--plant_sim.duration_s", "20"};
  a.insert(a.end(), bench.begin(), bench.end());
  std::vector<std::string> b = {"simulate", "-o", dir + "/carry_b.csv", "--plant_sim.duration_s", "4", "--every", "1"};
  b.insert(b.end(), bench.begin(), bench.end());
  b.insert(b.end(), session_b.begin(), session_b.end());
  for (const auto& [args, tag] : std::vector<std::pair<std::vector<std::string>, std::string>>{
           {a, "simulate_a"},
           {{"calibrate", dir + "/carry_a.csv", "-o", dir + "/carry_cal.toml"}, "calibrate"},
           {b, "simulate_b"},
           {{"estimate", dir + "/carry_b.csv", "--calibration", dir + "/carry_cal.toml", "-o",
             dir + "/carry_b_est.csv"},
            "estimate"},
           {{"estimate", dir + "/carry_b.csv", "--calibration", dir + "/carry_cal.toml", "--no-offset-tracking", "-o",
             dir + "/carry_b_untracked.csv"},
            "estimate_untracked"}}) {
    const auto run = lucid(args, tag);
    ASSERT_EQ(run.first, 0) << tag << ": " << run.second;
  }
  const auto offline_rmse_of = [](const std::string& path) {
    const tools::CsvTable offline = tools::read_csv(path);
    const auto& est = offline.data[offline.require({"f_i_est"}, "offline")];
    const auto& truth = offline.data[offline.require({"f_i_true"}, "offline")];
    const auto& time = offline.data[offline.require({"t"}, "offline")];
    double se = 0.0;
    std::size_t n = 0;
    for (std::size_t k = 0; k < offline.rows(); ++k) {
      if (time[k] < 0.5) continue;  // the plant's metrics window (plant_sim.metrics_start_s)
      se += (est[k] - truth[k]) * (est[k] - truth[k]);
      ++n;
    }
    return std::sqrt(se / static_cast<double>(n));
  };
  const double offline_rmse = offline_rmse_of(dir + "/carry_b_est.csv");
  const double offline_untracked_rmse = offline_rmse_of(dir + "/carry_b_untracked.csv");

  std::vector<std::string> live = {"--controller.signal_source", "sensor", "--config", dir + "/carry_cal.toml"};
  live.insert(live.end(), bench.begin() + 2, bench.end());  // the mode is run_lockstep's
  live.insert(live.end(), session_b.begin(), session_b.end());
  const auto r = run_lockstep(17550, "ff", 4.0, "carry", "", live);
  ASSERT_EQ(r.plant_rc, 0) << r.plant_log;
  EXPECT_EQ(testing::json_number(r.summary, "estimates_missing"), 0);
  std::vector<std::string> live_untracked = live;
  live_untracked.insert(live_untracked.end(), {"--calibration.offset_tracking", "false"});
  const auto u = run_lockstep(17559, "ff", 4.0, "carry_untracked", "", live_untracked);
  ASSERT_EQ(u.plant_rc, 0) << u.plant_log;
  const double live_rmse = testing::json_number(r.summary, "estimate_rmse_n");
  const double live_untracked_rmse = testing::json_number(u.summary, "estimate_rmse_n");
  std::printf(
      "calibrated on session A, session B: live RMSE %.3f N, offline %.3f N; without offset tracking live %.3f N, "
      "offline %.3f N (against the true force)\n",
      live_rmse, offline_rmse, live_untracked_rmse, offline_untracked_rmse);
  // The live path adds nothing to the error (both against the true force; live, the IMU rows are
  // used only when fresh, offline every row holds the last IMU sample), and the calibration
  // carries over: the old default (positions and deflection among the terms) was 726 N off here.
  EXPECT_NEAR(live_untracked_rmse, offline_untracked_rmse, 0.1)
      << "live " << live_untracked_rmse << " N, offline " << offline_untracked_rmse << " N";
  EXPECT_LT(live_untracked_rmse, 2.0);
  EXPECT_LT(offline_untracked_rmse, 2.0);
  // With offset tracking (the calibration's default) the TOML's tracker runs live too. Session B
  // has no force offset and lasts 4 s, starting with a -17 N swing: its f_i averages -2.2 N, not
  // the calibration's 0, and the tracker takes part of that for an offset. What it may cost here
  // is bounded; what it gains with an offset is AgnosticOffset.* and scripts/bench estimation-ic2d.
  EXPECT_LT(live_rmse, 3.5);
  EXPECT_LT(offline_rmse, 3.5);
}

TEST(LcmLockstep, LucidRequestTareTaresTheLiveEstimatorOverLcm) {
  // The bench at rest (no human force, quiet encoders), the agnostic model with a calibration
  // whose load cell read 3 N at rest: `lucid request tare` asks lucid-estimator over LCM, waits
  // for the tare's end and prints the correction (~ +3 N: the estimate at rest is ~ 0 N).
  const std::string dir = ::testing::TempDir();
  const std::string url = testing::lcm_url_for_port(17551);
  (void)testing::throwaway_key();  // $LUCID_KEY_FILE, for the estimator and lucid request
  const std::vector<std::string> common = {"--lcm-url",
                                           url,
                                           "--log-level",
                                           "warn",
                                           "--estimator.model",
                                           "agnostic",
                                           "--controller.signal_source",
                                           "sensor",
                                           "--controller.mode",
                                           "disabled",
                                           "--calibration.rest_s",
                                           "1",
                                           "--calibration.rest_force_n",
                                           "3",
                                           "--human_force.amplitudes_n",
                                           "0,0,0",
                                           "--sensors.velocity_noise_m_per_s",
                                           "1e-5"};
  ChildProcess estimator(LUCID_ESTIMATOR_EXE, common, dir + "/tare_estimator.log");
  ChildProcess controller(LUCID_CONTROLLER_EXE, common, dir + "/tare_controller.log");
  std::vector<std::string> plant_args = common;
  plant_args.insert(plant_args.end(), {"--duration", "6", "--plant_sim.startup_timeout_s", "30"});
  ChildProcess plant(LUCID_PLANT_SIM_EXE, plant_args, dir + "/tare_plant.log");
  const auto request = [&](const std::string& seconds, const std::string& tag) {
    ChildProcess r(LUCID_EXE, {"request", "tare", seconds, "--lcm-url", url, "--timeout", "3", "--session", "5"},
                   dir + "/tare_request_" + tag + ".log");
    const int rc = r.wait(30.0);
    return std::make_pair(rc, r.output());
  };
  const auto absurd = request("50", "absurd");
  EXPECT_EQ(absurd.first, 1) << absurd.second;
  EXPECT_NE(absurd.second.find("REFUSED: tare_s = 50"), std::string::npos) << absurd.second;
  // A tare needs the controller seen disarmed in the last second: until the controller, started
  // beside the estimator, has published its first status (a loaded CI machine once took longer
  // than the two requests), the estimator rightly refuses with that reason. Only that refusal is
  // retried, for 5 s at most (the plant runs 6 s).
  auto done = request("0.5", "done");
  for (int attempt = 0;
       attempt < 10 && done.second.find("no CONTROLLER_STATUS in the last second") != std::string::npos; ++attempt) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    done = request("0.5", "done");
  }
  EXPECT_EQ(done.first, 0) << done.second;
  EXPECT_NE(done.second.find("tare DONE, correction +"), std::string::npos) << done.second;
  const std::string key = "tare DONE, correction ";
  const auto at = done.second.find(key);
  ASSERT_NE(at, std::string::npos) << done.second;
  EXPECT_NEAR(std::stod(done.second.substr(at + key.size())), 3.0, 0.5) << done.second;
  EXPECT_EQ(plant.wait(60.0), 0) << plant.output();
  EXPECT_EQ(estimator.stop(10.0), 0);
  EXPECT_EQ(controller.stop(10.0), 0);
}

TEST(LcmLockstep, ARestartedPlantIsServedByTheRunningEstimatorAndController) {
  // A new plant-sim (a new stream id, seq 0 again) must not be ignored as "out of order": once
  // the old stream has been silent for loop.stream_timeout_s it takes over (docs/SAFETY.md).
  const std::string dir = ::testing::TempDir();
  const std::string url = testing::lcm_url_for_port(17409);
  std::vector<std::string> common = {"--lcm-url", url, "--log-level", "warn"};
  common.insert(common.end(), kSimControllerArgs.begin(), kSimControllerArgs.end());
  ChildProcess estimator(LUCID_ESTIMATOR_EXE, {"--lcm-url", url}, dir + "/lucid_restart_estimator.log");
  ChildProcess controller(LUCID_CONTROLLER_EXE, common, dir + "/lucid_restart_controller.log");
  for (int run = 0; run < 2; ++run) {
    const std::string summary = dir + "/lucid_restart_" + std::to_string(run) + ".json";
    std::vector<std::string> args = common;
    args.insert(args.end(), {"--clock", "lockstep", "--duration", "0.5", "--summary", summary,
                             "--plant_sim.startup_timeout_s", "10"});
    ChildProcess plant(LUCID_PLANT_SIM_EXE, args, dir + "/lucid_restart_plant_" + std::to_string(run) + ".log");
    ASSERT_EQ(plant.wait(60.0), 0) << "run " << run << ": " << plant.output();
    const std::string json = testing::read_file(summary);
    EXPECT_EQ(testing::json_number(json, "estimates_missing"), 0) << run;
    EXPECT_EQ(testing::json_number(json, "lockstep_timeouts"), 0) << run;
    EXPECT_EQ(testing::json_number(json, "controller_mode_seen"), 4) << run;  // FULL again after the restart
  }
  EXPECT_EQ(estimator.stop(10.0), 0);
  EXPECT_NE(estimator.output().find("1 stream restarts"), std::string::npos) << estimator.output();
  EXPECT_EQ(controller.stop(10.0), 0);
  EXPECT_NE(controller.output().find("took over (the previous one was silent for 0.5 s): supervisor reset"),
            std::string::npos)
      << controller.output();
}

TEST(LcmLockstep, PlantFailsClearlyWithoutAController) {
  const std::string dir = ::testing::TempDir();
  ChildProcess plant(LUCID_PLANT_SIM_EXE,
                     {"--lcm-url", testing::lcm_url_for_port(17403), "--clock", "lockstep", "--duration", "1",
                      "--plant_sim.startup_timeout_s", "0.5"},
                     dir + "/lucid_alone_plant.log");
  EXPECT_EQ(plant.wait(30.0), 1);
  EXPECT_NE(plant.output().find("no command answered the first sample"), std::string::npos) << plant.output();
}

TEST(LcmLockstep, EstimatorStopsCleanlyOnSigint) {
  const std::string dir = ::testing::TempDir();
  ChildProcess estimator(LUCID_ESTIMATOR_EXE, {"--lcm-url", testing::lcm_url_for_port(17404)},
                         dir + "/lucid_sigint_estimator.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_TRUE(estimator.running());
  EXPECT_EQ(estimator.stop(5.0), 0);
  EXPECT_NE(estimator.output().find("stopped:"), std::string::npos) << estimator.output();
}

}  // namespace
}  // namespace lucid
