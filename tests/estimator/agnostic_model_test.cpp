// SPDX-License-Identifier: MIT
// The attachment-agnostic model on the simulated bench (its calibration defaults are the
// plant's robot): it tracks f_i without a strap model, and its NIS gate keeps an outlier out.
#include "lucid/estimator/agnostic_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "lucid/estimator/agnostic_setup.hpp"
#include "lucid/plant_sim/sim_setup.hpp"

namespace lucid::estimator {
namespace {

struct Run {
  double rmse = 0.0;
  double max_jump_after_outlier = 0.0;
  int gated = 0;
};

Run run(double gate_probability, bool outlier) {
  SystemConfig c;
  c.estimator.model = "agnostic";
  c.controller.signal_source = "sensor";
  c.estimator.nis_gate_probability = gate_probability;
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  agnostic::Estimator<double> est(agnostic_config(c, 1.0 / c.loop.rate_hz));
  Run r;
  double se = 0.0;
  int n = 0;
  for (int k = 0; k < 20000; ++k) {
    const auto m = sim.measure();
    const auto truth = sim.truth();
    const bool fresh_acc = (m.fresh & sensor_bit::kXddR) != 0U;
    double acc = fresh_acc ? m.xdd_r : std::nan("");
    if (outlier && k >= 10000 && fresh_acc && k < 10013) acc += 300.0;  // one IMU sample 300 m/s^2 off
    agnostic::Output<double> out{};
    est.step({m.x_r, m.xd_r, acc, m.f_r, m.x_h, m.xd_h, m.xdd_h}, out);
    if (out.gated) ++r.gated;
    if (k > 10000 && k < 10200)
      r.max_jump_after_outlier = std::max(r.max_jump_after_outlier, std::fabs(out.f_i - truth.out.f_i));
    if (k > 5000) {
      se += (out.f_i - truth.out.f_i) * (out.f_i - truth.out.f_i);
      ++n;
    }
    sim.advance(0.0);
  }
  r.rmse = std::sqrt(se / n);
  return r;
}

TEST(AgnosticModel, TracksTheInteractionForceWithoutAStrapModel) {
  const auto r = run(0.0, false);
  EXPECT_LT(r.rmse, 1.0);  // 23 N RMS human force
  EXPECT_EQ(r.gated, 0);
}

TEST(AgnosticModel, NisGateKeepsAnAccelerationOutlierOut) {
  const auto open = run(0.0, true);
  const auto gated = run(1e-6, true);
  EXPECT_GE(gated.gated, 1);
  EXPECT_GT(open.max_jump_after_outlier, 3.0 * gated.max_jump_after_outlier)
      << "ungated " << open.max_jump_after_outlier << " N, gated " << gated.max_jump_after_outlier << " N";
  EXPECT_LT(gated.rmse, 1.0);
}

// A tare (agnostic_model.hpp): the robot at rest pushing f_r = 10 N on a sensor whose offset the
// calibration does not know; at rest the calibration's load cell read 3 N.
struct TareBench {
  static SystemConfig config() {
    SystemConfig c;
    c.estimator.model = "agnostic";
    c.controller.signal_source = "sensor";
    c.calibration.rest_s = 2.0;
    c.calibration.rest_force_n = 3.0;
    c.calibration.session_offset_std_n = 5.5;
    c.calibration.tare_offset_std_n = 1.5;
    return c;
  }
  explicit TareBench(const SystemConfig& c = config()) : est(agnostic_config(c, 1.0 / c.loop.rate_hz)) {}
  agnostic::Output<double> step(double xd_r = 0.0, double f_r = 10.0) {
    const double nan = std::nan("");
    agnostic::Output<double> out{};
    est.step({0.01, xd_r, 0.0, f_r, nan, nan, nan}, out);
    return out;
  }
  agnostic::Output<double> steps(int n) {
    agnostic::Output<double> out{};
    for (int k = 0; k < n; ++k) out = step();
    return out;
  }
  agnostic::Estimator<double> est;
};

TEST(AgnosticTare, AtRestTheEstimateReadsTheCalibrationsRestForceAndItsVarianceShrinks) {
  TareBench b;
  const auto before = b.steps(2000);
  EXPECT_NEAR(before.f_i, 10.0, 0.05);  // all of f_r: the offset is unknown
  const double filter_var = before.var_f_i - 5.5 * 5.5;
  EXPECT_GT(filter_var, 0.0);
  ASSERT_EQ(b.est.begin_tare(500), agnostic::TareStatus::kRunning);
  auto out = b.steps(499);
  EXPECT_EQ(b.est.tare().status, agnostic::TareStatus::kRunning);
  EXPECT_NEAR(out.f_i, 10.0, 0.05);  // nothing changes before the tare is done
  out = b.steps(1);
  EXPECT_EQ(b.est.tare().status, agnostic::TareStatus::kDone);
  EXPECT_NEAR(b.est.tare().correction_n, -7.0, 0.05);
  EXPECT_NEAR(out.f_i, 10.0, 0.05);  // the correction fades in over estimator.tare_ramp_s: no step
  const auto ramp = static_cast<int>(TareBench::config().estimator.tare_ramp_s * 5000.0);
  double previous = out.f_i, largest_step = 0.0;
  for (int k = 0; k < ramp; ++k) {
    out = b.step();
    largest_step = std::max(largest_step, std::fabs(out.f_i - previous));
    previous = out.f_i;
  }
  EXPECT_LT(largest_step, 1.5 * 7.0 / ramp);
  EXPECT_NEAR(out.f_i, 3.0, 0.05);
  EXPECT_NEAR(out.state(agnostic::kFi), out.f_i, 1e-12);
  EXPECT_NEAR(out.var_f_i - 1.5 * 1.5, filter_var, 0.1 * filter_var);  // the session std is replaced
}

TEST(AgnosticTare, MotionDuringTheTareLeavesTheEstimateAlone) {
  TareBench b;
  b.steps(2000);
  ASSERT_EQ(b.est.begin_tare(500), agnostic::TareStatus::kRunning);
  b.steps(100);
  b.step(0.02);  // 2 cm/s: above the 5 mm/s tolerance
  EXPECT_EQ(b.est.tare().status, agnostic::TareStatus::kMoved);
  EXPECT_FALSE(b.est.tare().applied);
  EXPECT_NEAR(b.steps(10).f_i, 10.0, 0.1);
}

TEST(AgnosticTare, WithoutARestReferenceOrWithAnAbsurdCorrectionItIsRefused) {
  SystemConfig none = TareBench::config();
  none.calibration.rest_s = 0.0;
  TareBench no_reference(none);
  no_reference.steps(10);
  EXPECT_EQ(no_reference.est.begin_tare(100), agnostic::TareStatus::kNoReference);
  EXPECT_NEAR(no_reference.steps(200).f_i, 10.0, 0.1);

  SystemConfig tight = TareBench::config();
  tight.estimator.tare_max_correction_n = 5.0;  // the 7 N needed is more
  TareBench absurd(tight);
  absurd.steps(2000);
  ASSERT_EQ(absurd.est.begin_tare(100), agnostic::TareStatus::kRunning);
  absurd.steps(100);
  EXPECT_EQ(absurd.est.tare().status, agnostic::TareStatus::kImplausible);
  EXPECT_NEAR(absurd.steps(10).f_i, 10.0, 0.1);
}

TEST(AgnosticTare, ATareThatCannotCountItsSamplesIsCancelledAndCancelKeepsTheOldCorrection) {
  TareBench b;
  b.steps(2000);
  ASSERT_EQ(b.est.begin_tare(100), agnostic::TareStatus::kRunning);
  const double nan = std::nan("");
  agnostic::Output<double> out{};
  for (int k = 0; k < 201; ++k) b.est.step({0.01, nan, 0.0, 10.0, nan, nan, nan}, out);  // no xd_r: not counted
  EXPECT_EQ(b.est.tare().status, agnostic::TareStatus::kCancelled);
  EXPECT_FALSE(b.est.tare().applied);
  ASSERT_EQ(b.est.begin_tare(100), agnostic::TareStatus::kRunning);
  b.steps(50);
  b.est.cancel_tare();
  EXPECT_EQ(b.est.tare().status, agnostic::TareStatus::kCancelled);
  EXPECT_NEAR(b.steps(200).f_i, 10.0, 0.1);
}

TEST(AgnosticTare, ANewTareKeepsTheOldCorrectionUntilItIsDoneAndARestartKeepsIt) {
  TareBench b;
  b.steps(2000);
  b.est.begin_tare(200);
  b.steps(200);
  ASSERT_EQ(b.est.tare().status, agnostic::TareStatus::kDone);
  b.steps(2500);  // the ramp
  b.est.begin_tare(200);
  EXPECT_NEAR(b.steps(100).f_i, 3.0, 0.05);  // still the first correction
  b.step(0.5);                               // moved: the second tare fails, the first holds
  EXPECT_EQ(b.est.tare().status, agnostic::TareStatus::kMoved);
  EXPECT_NEAR(b.steps(2000).f_i, 3.0, 0.1);
  const auto kept = b.est.tare();
  b.est = agnostic::Estimator<double>(agnostic_config(TareBench::config(), 1.0 / 5000.0));
  b.est.restore_tare(kept);
  EXPECT_NEAR(b.steps(2000).f_i, 3.0, 0.1);
}

}  // namespace
}  // namespace lucid::estimator

// The float build (the MCU's Scalar) of the whole model compiles with the project's warnings.
template class lucid::estimator::agnostic::Estimator<float>;
