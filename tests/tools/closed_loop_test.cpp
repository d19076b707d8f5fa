// SPDX-License-Identifier: MIT
// In-process closed loop (plant + estimator + controller, lockstep semantics).
#include "lucid/tools/closed_loop.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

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
