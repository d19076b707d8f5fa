// SPDX-License-Identifier: MIT
// The bench estimator on simulated plant data (independent plant code), and every kind of bad
// input: NaN/Inf, out of range, gaps, divergence.
#include "lucid/estimator/bench_estimator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "lucid/estimator/bench_setup.hpp"
#include "lucid/plant_sim/sim_setup.hpp"

namespace lucid::estimator {
namespace {

using bench::Estimator;
using bench::Output;
using bench::Sample;

Sample<double> to_sample(const plant_sim::Measured& m) {
  return {m.x_r, m.xd_r, m.xdd_r, m.f_r, m.x_h, m.xd_h, m.xdd_h, m.f_i, m.valid, m.fresh};
}

struct RunResult {
  double rmse_n;
  double max_abs_error_n;
  double rms_f_i_n;
  double mean_normalised_error_sq;  // E[err² / var_f_i]: ≈ 1 for a consistent filter
};

// Open loop, robot driven by its own force so both masses move.
RunResult run(const SystemConfig& c, double seconds) {
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  Estimator<double> est(bench_config(c));
  double se = 0, sf = 0, sn = 0, max_err = 0;
  int n = 0;
  const auto ticks = static_cast<int>(seconds * c.loop.rate_hz);
  for (int k = 0; k < ticks; ++k) {
    const auto meas = sim.measure();
    const auto truth = sim.truth();
    Output<double> out{};
    est.step(to_sample(meas), out);
    if (k > 2500) {  // skip the first 0.5 s: initial convergence
      const double err = out.f_i - truth.out.f_i;
      se += err * err;
      sf += truth.out.f_i * truth.out.f_i;
      sn += err * err / out.var_f_i;
      max_err = std::max(max_err, std::fabs(err));
      ++n;
    }
    sim.advance(40.0 * std::sin(2.0 * M_PI * 0.8 * sim.time_s()));
  }
  return {std::sqrt(se / n), max_err, std::sqrt(sf / n), sn / n};
}

TEST(BenchEstimator, AccurateOnTheNominalBench) {
  SystemConfig c;
  const auto r = run(c, 8.0);
  // Documented bound (README): RMSE below 1 % of the RMS interaction force, here < 0.2 N.
  EXPECT_LT(r.rmse_n, 0.2) << "rms f_i " << r.rms_f_i_n;
  EXPECT_LT(r.rmse_n, 0.01 * r.rms_f_i_n);
  EXPECT_LT(r.max_abs_error_n, 1.0);
}

TEST(BenchEstimator, KnownPerChannelDelaysAreCompensated) {
  // Thesis Figs. 3.10/3.11: a late acceleration hurts most. IMUs 10 ms late, encoders 2 ms.
  SystemConfig late;
  late.sensors.acceleration_delay_s = 0.010;
  late.sensors.position_delay_s = 0.002;
  SystemConfig compensated = late;
  compensated.estimator.acceleration_delay_s = 0.010;
  compensated.estimator.position_delay_s = 0.002;
  const auto ideal = run(SystemConfig{}, 6.0);
  const auto uncompensated = run(late, 6.0);
  const auto fixed = run(compensated, 6.0);
  std::printf("  RMSE without delays %.4f N, delays uncompensated %.4f N, compensated %.4f N\n", ideal.rmse_n,
              uncompensated.rmse_n, fixed.rmse_n);
  EXPECT_LT(fixed.rmse_n, 0.5 * uncompensated.rmse_n)
      << "compensated " << fixed.rmse_n << " N, uncompensated " << uncompensated.rmse_n << " N";
  EXPECT_LT(fixed.rmse_n, 2.0 * ideal.rmse_n + 0.05) << "ideal " << ideal.rmse_n << " N";
}

TEST(BenchEstimator, ExoskeletonCaseWithoutHumanPositionOrLoadCell) {
  // No x_h, no xd_h: only the robot's encoder, velocity and both IMUs.
  SystemConfig c;
  c.estimator.measurements = {"x_r", "xd_r", "xdd_r", "xdd_h"};
  const auto r = run(c, 8.0);
  EXPECT_LT(r.rmse_n, 2.0) << "rms f_i " << r.rms_f_i_n;
  EXPECT_LT(r.rmse_n, 0.1 * r.rms_f_i_n);
}

TEST(BenchEstimator, WaitsForAPositionBeforeInitialising) {
  SystemConfig c;
  Estimator<double> est(bench_config(c));
  Output<double> out{};
  Sample<double> s{0, 0, 0, 0, 0, 0, 0, 0, sensor_bit::kXdR | sensor_bit::kFr, sensor_bit::kXdR | sensor_bit::kFr};
  est.step(s, out);
  EXPECT_TRUE(out.status & estimate_status::kNotInitialised);
  EXPECT_FALSE(est.initialised());
  s.valid = s.fresh = sensor_bit::kXr | sensor_bit::kXh | sensor_bit::kFr;
  s.x_r = 0.002;  // 20 N preload
  est.step(s, out);
  EXPECT_TRUE(est.initialised());
  EXPECT_EQ(out.status, 0U);
  EXPECT_NEAR(out.f_i, 10000.0 * 0.002, 1e-9);
}

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    plant_sim::Simulation sim(plant_sim::simulation_params(config_));
    for (int k = 0; k < 500; ++k) {
      samples_.push_back(to_sample(sim.measure()));
      sim.advance(0.0);
    }
  }
  // Runs two estimators over the samples; at tick `at`, `a` gets `bad` and `b` gets the same
  // sample with the bad channel's valid bit cleared. Both must end identical.
  void expect_rejected_like_missing(int at, Sample<double> bad, uint32_t channel) {
    Estimator<double> a(bench_config(config_));
    Estimator<double> b(bench_config(config_));
    for (int k = 0; k < static_cast<int>(samples_.size()); ++k) {
      Output<double> oa{}, ob{};
      Sample<double> sb = samples_[k];
      Sample<double> sa = samples_[k];
      if (k == at) {
        sa = bad;
        sb = bad;
        sb.valid &= ~channel;
      }
      a.step(sa, oa);
      b.step(sb, ob);
      if (k == at) {
        EXPECT_TRUE(oa.status & estimate_status::kRejectedSample);
        EXPECT_FALSE(ob.status & estimate_status::kRejectedSample);
      }
      ASSERT_TRUE(oa.state.allFinite());
      EXPECT_EQ(oa.state, ob.state) << "tick " << k;
    }
  }
  SystemConfig config_;
  std::vector<Sample<double>> samples_;
};

TEST_F(BadInput, NanPositionNeverEntersTheState) {
  Sample<double> s = samples_[200];
  s.x_r = std::nan("");
  expect_rejected_like_missing(200, s, sensor_bit::kXr);
}

TEST_F(BadInput, InfiniteAccelerationIsRejected) {
  Sample<double> s = samples_[200];
  s.xdd_h = std::numeric_limits<double>::infinity();
  s.fresh |= sensor_bit::kXddH;
  expect_rejected_like_missing(200, s, sensor_bit::kXddH);
}

TEST_F(BadInput, OutOfRangeVelocityIsRejected) {
  Sample<double> s = samples_[300];
  s.xd_h = 1e6;
  expect_rejected_like_missing(300, s, sensor_bit::kXdH);
}

TEST_F(BadInput, NanActuatorForceSkipsTheUpdate) {
  Estimator<double> est(bench_config(config_));
  Output<double> out{};
  for (int k = 0; k < 100; ++k) est.step(samples_[k], out);
  Sample<double> s = samples_[100];
  s.f_r = std::nan("");
  est.step(s, out);
  EXPECT_TRUE(out.status & estimate_status::kRejectedSample);
  EXPECT_EQ(out.nis_dof, 0);
  EXPECT_TRUE(out.state.allFinite());
  EXPECT_TRUE(std::isfinite(out.f_i));
}

TEST_F(BadInput, GapPredictsOverTheMissingTicks) {
  Estimator<double> with_gap(bench_config(config_));
  Estimator<double> reference(bench_config(config_));
  Output<double> out{};
  for (int k = 0; k < 100; ++k) {
    with_gap.step(samples_[k], out);
    reference.step(samples_[k], out);
  }
  // Reference: ticks 100 and 101 arrive with no measurement rows (prediction only).
  for (int k = 100; k < 102; ++k) {
    Sample<double> s = samples_[k];
    s.fresh = 0;
    reference.step(s, out);
  }
  reference.step(samples_[102], out);
  Output<double> gap_out{};
  with_gap.step(samples_[102], gap_out, 3);
  EXPECT_LT((gap_out.state - out.state).norm(), 1e-12 * out.state.norm());
}

TEST_F(BadInput, LongGapRestartsAndFlagsStale) {
  Estimator<double> est(bench_config(config_));
  Output<double> out{};
  for (int k = 0; k < 100; ++k) est.step(samples_[k], out);
  est.step(samples_[400], out, 300);
  EXPECT_TRUE(out.status & estimate_status::kStaleInput);
  EXPECT_EQ(est.resets(), 1);
  EXPECT_TRUE(est.initialised());
}

TEST_F(BadInput, DivergenceResetsWithinOneSample) {
  auto cfg = bench_config(config_);
  cfg.limits.max_variance = 1e-30;  // every covariance counts as diverged
  Estimator<double> est(cfg);
  Output<double> out{};
  est.step(samples_[0], out);
  est.step(samples_[1], out);
  EXPECT_TRUE(out.status & estimate_status::kDiverged);
  EXPECT_EQ(est.resets(), 1);
  EXPECT_TRUE(est.initialised());  // restarted from this very sample
  EXPECT_TRUE(std::isfinite(out.f_i));
}

}  // namespace
}  // namespace lucid::estimator

namespace lucid::estimator {
namespace {

TEST(BenchEstimator, KnownMeasurementDelayIsCompensated) {
  // All channels arrive 2 ms late; predicting the output ahead by the known delay removes
  // most of the lag error (open loop: the robot force is a known slow sine).
  SystemConfig c;
  c.sensors.delay_s = 0.002;
  const auto lagging = run(c, 6.0);
  c.estimator.measurement_delay_s = 0.002;
  const auto compensated = run(c, 6.0);
  EXPECT_LT(compensated.rmse_n, 0.7 * lagging.rmse_n) << lagging.rmse_n << " -> " << compensated.rmse_n;
}

}  // namespace
}  // namespace lucid::estimator

namespace lucid::estimator {
namespace {

TEST(BenchEstimator, ChiSquareQuantileMatchesTables) {
  // Tabulated chi-square quantiles (e.g. NIST/SEMATECH): p = 0.999 for 2, 4 and 6 dof.
  EXPECT_NEAR(chi_square_quantile(2, 0.999), 13.816, 1e-3);
  EXPECT_NEAR(chi_square_quantile(4, 0.999), 18.467, 1e-3);
  EXPECT_NEAR(chi_square_quantile(6, 0.999), 22.458, 1e-3);
  EXPECT_NEAR(chi_square_quantile(1, 0.95), 3.841, 1e-3);
  EXPECT_NEAR(chi_square_quantile(2, 0.95), -2.0 * std::log(0.05), 1e-9);  // closed form for 2 dof
}

TEST(BenchEstimator, NisGateRejectsAPlausibleOutlier) {
  // A 5 mm jump of the human encoder is plausible (passes the range check) but inconsistent
  // with the model: gated, it leaves the estimate alone; ungated, it corrupts it.
  SystemConfig c;
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  SystemConfig gated_cfg = c;
  gated_cfg.estimator.nis_gate_probability = 1e-6;
  Estimator<double> gated(bench_config(gated_cfg));
  Estimator<double> open(bench_config(c));
  double gated_err = 0.0, open_err = 0.0;
  bool flagged = false;
  for (int k = 0; k < 3000; ++k) {
    auto m = sim.measure();
    const double truth = sim.truth().out.f_i;
    if (k == 2000) m.x_h += 0.005;
    Output<double> og{}, oo{};
    gated.step(to_sample(m), og);
    open.step(to_sample(m), oo);
    if (k == 2000) {
      flagged = (og.status & estimate_status::kGatedOutlier) != 0U;
      EXPECT_FALSE(oo.status & estimate_status::kGatedOutlier);
    }
    if (k >= 2000 && k < 2010) {
      gated_err = std::max(gated_err, std::fabs(og.f_i - truth));
      open_err = std::max(open_err, std::fabs(oo.f_i - truth));
    }
    sim.advance(0.0);
  }
  EXPECT_TRUE(flagged);
  EXPECT_LT(gated_err, 1.0);
  EXPECT_GT(open_err, 5.0);
}

}  // namespace
}  // namespace lucid::estimator
