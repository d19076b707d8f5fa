// SPDX-License-Identifier: MIT
// The attachment-agnostic model on the simulated bench (its calibration defaults are the
// plant's robot): it tracks f_i without a strap model, and its NIS gate keeps an outlier out.
#include "lucid/estimator/agnostic_model.hpp"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace lucid::estimator
