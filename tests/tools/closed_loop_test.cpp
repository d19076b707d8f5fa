// SPDX-License-Identifier: MIT
// In-process closed loop (plant + estimator + controller, lockstep semantics).
#include "lucid/tools/closed_loop.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace lucid::tools {
namespace {

SystemConfig nominal(const std::string& mode, double seconds = 4.0) {
  SystemConfig c;
  c.controller.mode = mode;
  c.plant_sim.duration_s = seconds;
  return c;
}

TEST(ClosedLoop, FullControllerIsTransparentOnTheNominalBench) {
  const auto passive = run_closed_loop(nominal("disabled"));
  const auto full = run_closed_loop(nominal("full"));
  EXPECT_GT(passive.rms_f_i_n, 5.0);  // the human really drags the passive robot
  const double ratio = full.rms_f_i_n / passive.rms_f_i_n;
  EXPECT_LT(ratio, 0.03);
  EXPECT_LT(full.estimate_rmse_n, 0.2);
  EXPECT_EQ(full.safe_stops, 0);
  EXPECT_EQ(full.saturated, 0);
}

TEST(ClosedLoop, EachControllerTermHelps) {
  const double ff = run_closed_loop(nominal("ff")).rms_f_i_n;
  const double ff_acc = run_closed_loop(nominal("ff_acc")).rms_f_i_n;
  const double full = run_closed_loop(nominal("full")).rms_f_i_n;
  EXPECT_LT(ff_acc, ff);
  EXPECT_LT(full, ff_acc);
}

TEST(ClosedLoop, SameSeedSameNumbersOtherSeedOtherNumbers) {
  auto c = nominal("full", 1.0);
  const auto a = run_closed_loop(c);
  const auto b = run_closed_loop(c);
  EXPECT_EQ(a.rms_f_i_n, b.rms_f_i_n);
  EXPECT_EQ(a.estimate_rmse_n, b.estimate_rmse_n);
  c.plant_sim.seed = 99;
  EXPECT_NE(run_closed_loop(c).estimate_rmse_n, a.estimate_rmse_n);
}

// ClosedLoopOptions::reuse_covariance (lucid-closed-loop --reuse-covariance, the fast sim-speed
// variant): the board's covariance schedule in the host loop. While both runs see the same
// sensor readings, the estimate and the command stay within what the schedule's own tests
// bound. The tiny difference moves the plant, and sooner or later an encoder reading one count
// apart (1 um: 0.01 N of strap force) sends the two runs down different, equally good paths:
// from there the loop's figures are compared.
TEST(ClosedLoop, TheCovarianceScheduleGivesTheComputedLoop) {
  const SystemConfig c = nominal("full", 3.0);
  std::vector<TickRecord> computed_ticks, schedule_ticks;
  const auto computed = run_closed_loop(c, [&](const TickRecord& t) { computed_ticks.push_back(t); });
  const auto schedule = run_closed_loop(c, [&](const TickRecord& t) { schedule_ticks.push_back(t); }, {true});
  ASSERT_EQ(computed_ticks.size(), schedule_ticks.size());
  std::size_t same_readings = 0;
  double worst_estimate = 0.0, worst_command = 0.0;
  int differing = 0;
  for (; same_readings < computed_ticks.size(); ++same_readings) {
    const TickRecord& a = computed_ticks[same_readings];
    const TickRecord& b = schedule_ticks[same_readings];
    if (a.sensed.x_r != b.sensed.x_r || a.sensed.x_h != b.sensed.x_h) break;
    worst_estimate = std::max(worst_estimate, std::fabs(b.f_i_est - a.f_i_est));
    worst_command = std::max(worst_command, std::fabs(b.f_r - a.f_r));
    differing += b.f_i_est != a.f_i_est;
  }
  EXPECT_GT(same_readings, 1000U) << "the runs parted before the schedule had settled: this compares little";
  EXPECT_GT(differing, 0) << "the schedule was never used: this compares the computed loop with itself";
  EXPECT_LT(worst_estimate, 1e-4);  // N; the double bound of BenchEstimator.TheCovarianceSchedule*
  EXPECT_LT(worst_command, 1e-3);   // N; the law scales the estimate by K_pf = 8 and its rate by K_df
  // Then two paths of the same bench: the same transparency and estimate error.
  EXPECT_NEAR(schedule.rms_f_i_n, computed.rms_f_i_n, 0.02 * computed.rms_f_i_n);
  EXPECT_NEAR(schedule.estimate_rmse_n, computed.estimate_rmse_n, 0.02 * computed.estimate_rmse_n);
  EXPECT_EQ(schedule.safe_stops, computed.safe_stops);
  EXPECT_EQ(schedule.saturated, computed.saturated);
}

TEST(ClosedLoop, SaturationLimitsTheCommand) {
  auto c = nominal("full", 2.0);
  c.actuator.force_limit_n = 20.0;
  double max_f_r = 0.0;
  const auto m = run_closed_loop(c, [&](const TickRecord& r) { max_f_r = std::max(max_f_r, std::fabs(r.f_r)); });
  EXPECT_GT(m.saturated, 0);
  EXPECT_LE(max_f_r, 20.0);
}

}  // namespace
}  // namespace lucid::tools
