// SPDX-License-Identifier: MIT
// The attachment-agnostic model on the simulated bench (its calibration defaults are the
// plant's robot): it tracks f_i without a strap model, and its NIS gate keeps an outlier out.
#include "lucid/estimator/agnostic_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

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
    c.calibration.session_offset_dof = 0.0;  // Gaussian priors: the closed forms below
    c.calibration.tare_offset_dof = 0.0;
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

// Offset tracking (agnostic_model.hpp): a session whose f_r sensor carries an offset the
// calibration did not see. The calibration session (seed 1, no offset) gives the mean f_i the
// tracker pulls towards; the session itself has another seed and a 6 N offset.
struct OffsetSession {
  static SystemConfig config(bool tracking, double robot_force_offset_n, int64_t seed) {
    SystemConfig c;
    c.estimator.model = "agnostic";
    c.controller.signal_source = "sensor";
    c.sensors.robot_force_offset_n = robot_force_offset_n;
    c.plant_sim.seed = seed;
    c.calibration.session_offset_std_n = 5.5;
    c.calibration.session_offset_dof = 0.0;  // a Gaussian prior (AStudentPrior... below has the t)
    c.calibration.offset_tracking = tracking;
    c.calibration.interaction_noise_n2_s = 60.0;
    c.calibration.offset_forget_s = 30.0;
    return c;
  }
  /// Mean of the true f_i over `steps` ticks of the calibration session.
  static double calibration_mean(int steps) {
    plant_sim::Simulation sim(plant_sim::simulation_params(config(false, 0.0, 1)));
    double sum = 0.0;
    for (int k = 0; k < steps; ++k) {
      sum += sim.truth().out.f_i;
      sim.advance(0.0);
    }
    return sum / steps;
  }
  struct Tick {
    double f_i, var_f_i, truth;
  };
  static std::vector<Tick> run(bool tracking, double mean_n, int steps) {
    SystemConfig c = config(tracking, 6.0, 2);
    c.calibration.interaction_mean_n = mean_n;
    return run(c, steps);
  }
  static std::vector<Tick> run(const SystemConfig& c, int steps) {
    plant_sim::Simulation sim(plant_sim::simulation_params(c));
    agnostic::Estimator<double> est(agnostic_config(c, 1.0 / c.loop.rate_hz));
    std::vector<Tick> out;
    for (int k = 0; k < steps; ++k) {
      const auto m = sim.measure();
      const double acc = (m.fresh & sensor_bit::kXddR) != 0U ? m.xdd_r : std::nan("");
      agnostic::Output<double> o{};
      est.step({m.x_r, m.xd_r, acc, m.f_r, m.x_h, m.xd_h, m.xdd_h}, o);
      out.push_back({o.f_i, o.var_f_i, sim.truth().out.f_i});
      sim.advance(0.0);
    }
    return out;
  }
};

double mean_error(const std::vector<OffsetSession::Tick>& t, std::size_t from) {
  double sum = 0.0;
  for (std::size_t k = from; k < t.size(); ++k) sum += t[k].f_i - t[k].truth;
  return sum / static_cast<double>(t.size() - from);
}

TEST(AgnosticOffset, TrackingRemovesAForceSensorOffsetTheCalibrationDidNotSee) {
  constexpr int kSteps = 5000 * 40;  // 40 s at 5 kHz
  const double mean = OffsetSession::calibration_mean(kSteps);
  const auto off = OffsetSession::run(false, mean, kSteps);
  const auto on = OffsetSession::run(true, mean, kSteps);
  const std::size_t last_half = kSteps / 2;
  // The untracked estimate carries the offset (f_r reads 6 N too much: f_i looks 6 N larger).
  EXPECT_NEAR(mean_error(off, last_half), 6.0, 0.5);
  EXPECT_LT(std::fabs(mean_error(on, last_half)), 1.5) << "tracked bias over the last 20 s";
}

TEST(AgnosticOffset, TheTrackedOffsetIsTheBayesianMeanOfTheEstimateAndItsVarianceItsPosterior) {
  // Independent reference: the untracked estimate r_k = f_k - mean, weights e^{-(n-k) dt / tau},
  // offset = sum w r / (sum w dt + noise / std^2) in closed form, variance 1 / (1/std^2 + W / noise).
  constexpr int kSteps = 5000 * 20;
  const double mean = 0.7, dt = 1.0 / 5000.0, tau = 30.0, noise = 60.0, std0 = 5.5;
  const auto off = OffsetSession::run(false, mean, kSteps);
  const auto on = OffsetSession::run(true, mean, kSteps);
  const double decay = std::exp(-dt / tau);
  double w = 0.0, z = 0.0, worst = 0.0, worst_var = 0.0;
  for (int k = 0; k < kSteps; ++k) {
    const auto i = static_cast<std::size_t>(k);
    w = w * decay + dt;
    z = z * decay + dt * (off[i].f_i - mean);
    const double offset = z / (w + noise / (std0 * std0));
    worst = std::max(worst, std::fabs((off[i].f_i - offset) - on[i].f_i));
    const double var = 1.0 / (1.0 / (std0 * std0) + w / noise);
    worst_var = std::max(worst_var, std::fabs((off[i].var_f_i - std0 * std0 + var) - on[i].var_f_i));
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_LT(worst_var, 1e-6);
}

/// TareBench's robot at rest with offset tracking towards mean_n = 0 (noise 60 N^2 s, tau 30 s).
SystemConfig tracking_rest_config() {
  SystemConfig c = TareBench::config();
  c.calibration.offset_tracking = true;
  c.calibration.interaction_mean_n = 0.0;
  c.calibration.interaction_noise_n2_s = 60.0;
  c.calibration.offset_forget_s = 30.0;
  return c;
}

TEST(AgnosticOffset, ALongPushIsAbsorbedOnlyAsFarAsTheForgettingAllows) {
  // At rest pushing a steady 10 N for 60 s with mean_n = 0: the tracker takes the share
  // W / (W + W0) of it, W = tau (1 - e^{-t/tau}), W0 = noise / std^2; never all of it.
  TareBench b(tracking_rest_config());
  const auto out = b.steps(5000 * 60);
  const double w = 30.0 * (1.0 - std::exp(-60.0 / 30.0)), w0 = 60.0 / (5.5 * 5.5);
  EXPECT_NEAR(out.f_i, 10.0 * (1.0 - w / (w + w0)), 0.02);
  EXPECT_GT(out.f_i, 10.0 * w0 / (30.0 + w0) - 0.02);  // the bound over any duration
}

TEST(AgnosticOffset, WithTheStudentPriorAndBoundedEvidenceAHeldPushReadsLessButNeverMoreOrReversed) {
  // The defaults `lucid calibrate` writes on the shared recordings (t prior of 4 dof, evidence
  // 44 / W + 78.7 / W^2): the tracker takes most of a held 10 N push within seconds, but the
  // output stays between the calibration's mean (0 here) and the untracked estimate, and the
  // cap bounds what is taken.
  SystemConfig c = tracking_rest_config();
  c.calibration.session_offset_std_n = 4.3;
  c.calibration.session_offset_dof = 4.0;
  c.calibration.interaction_noise_n2_s = 44.0;
  c.calibration.interaction_noise_n2_s2 = 78.7;
  c.calibration.offset_forget_s = 120.0;
  c.calibration.offset_max_n = 6.0;
  SystemConfig off = c;
  off.calibration.offset_tracking = false;
  TareBench tracked(c), plain(off);
  for (int k = 0; k < 5000 * 60; ++k) {
    const auto a = tracked.step(), b = plain.step();
    if (k < 2500) continue;  // the filter's own start
    ASSERT_GE(a.f_i, -1e-9) << k;
    ASSERT_LE(a.f_i, b.f_i + 1e-9) << k;
    ASSERT_GE(a.f_i, b.f_i - 6.0 - 1e-9) << k << ": at most offset_max_n is taken";
  }
  EXPECT_NEAR(tracked.est.tracked_offset_n(), 6.0, 1e-12) << "a held 10 N push reaches the cap within a minute";
}

TEST(AgnosticOffset, TheTrackedOffsetNeverExceedsItsCap) {
  // A stuck or forged 100 N reading is not a sensor drift: at most offset_max_n is taken off.
  SystemConfig c = tracking_rest_config();
  c.calibration.offset_max_n = 5.0;
  TareBench b(c);
  agnostic::Output<double> out{};
  for (int k = 0; k < 5000 * 10; ++k) out = b.step(0.0, 100.0);
  EXPECT_GT(b.est.offset().mean_n, 90.0);
  EXPECT_EQ(b.est.tracked_offset_n(), 5.0);
  EXPECT_NEAR(out.f_i, 95.0, 0.05);
}

TEST(AgnosticOffset, ATareRestartsTheTrackerFromTheTaresPriorWithoutAStep) {
  TareBench b(tracking_rest_config());
  auto out = b.steps(5000 * 5);
  EXPECT_LT(out.f_i, 10.0 - 1.0);  // the tracker has taken part of the 10 N
  ASSERT_EQ(b.est.begin_tare(500), agnostic::TareStatus::kRunning);
  double previous = out.f_i, largest_step = 0.0;
  for (int k = 0; k < 500 + 2500; ++k) {
    out = b.step();
    largest_step = std::max(largest_step, std::fabs(out.f_i - previous));
    previous = out.f_i;
    if (k == 499) {
      ASSERT_EQ(b.est.tare().status, agnostic::TareStatus::kDone);
      EXPECT_NEAR(b.est.offset().weight_s, 1.0 / 5000.0, 1e-15);  // restarted: this sample only
    }
  }
  EXPECT_LT(largest_step, 0.01);
  out = b.steps(5000 * 5);
  // After the ramp the tare's 3 N, less what the tracker now takes with the tare's prior (1.5 N).
  const double w = b.est.offset().weight_s, w0 = 60.0 / (1.5 * 1.5);
  EXPECT_NEAR(b.est.tracked_offset_n(), b.est.offset().mean_n * w / (w + w0), 1e-9);
  EXPECT_GT(b.est.tracked_offset_n(), 0.3);
  EXPECT_NEAR(out.f_i, 3.0 - b.est.tracked_offset_n(), 0.05);
}

TEST(AgnosticOffset, BoundedEvidenceAStudentPriorAndTheVarianceScaleFollowTheirEquations) {
  // Independent reference, from agnostic_model.hpp's equations: W and the mean of r with
  // forgetting; the evidence precision p = W^2 / (noise W + noise2); with prior variance
  // std^2 / tau the offset m = mean pv p / (1 + pv p), its variance v = pv / (1 + pv p); then
  // tau = (dof + 1) / (dof + (m^2 + v) / std^2), and the output takes m and v with the new tau.
  // var_f_i = scale * the filter's own + v.
  constexpr int kSteps = 5000 * 20;
  const double mean = 0.7, dt = 1.0 / 5000.0, tau_s = 30.0, noise = 5.0, noise2 = 150.0, std0 = 1.5, dof = 3.0;
  const double scale = 2.5;
  const auto configure = [&](SystemConfig& c) {
    c.calibration.session_offset_std_n = std0;
    c.calibration.session_offset_dof = dof;
    c.calibration.interaction_noise_n2_s = noise;
    c.calibration.interaction_noise_n2_s2 = noise2;
    c.calibration.force_variance_scale = scale;
  };
  const auto run = [&](bool tracking) {
    SystemConfig c = OffsetSession::config(tracking, 6.0, 2);
    configure(c);
    c.calibration.interaction_mean_n = mean;
    return OffsetSession::run(c, kSteps);
  };
  const auto off = run(false), on = run(true);
  const double loss = -std::expm1(-dt / tau_s);
  double w = 0.0, r_mean = 0.0, tau = 1.0, worst = 0.0, worst_var = 0.0, last_m = 0.0;
  for (int k = 0; k < kSteps; ++k) {
    const auto i = static_cast<std::size_t>(k);
    w += dt - loss * w;
    r_mean += dt / w * ((off[i].f_i - mean) - r_mean);
    const double p = w * w / (noise * w + noise2);
    const auto posterior = [&](double& m, double& v) {
      const double pv = std0 * std0 / tau;
      m = r_mean * pv * p / (1.0 + pv * p);
      v = pv / (1.0 + pv * p);
    };
    double m = 0.0, v = 0.0;
    posterior(m, v);  // with the last tau: the step that updates it
    tau = (dof + 1.0) / (dof + (m * m + v) / (std0 * std0));
    posterior(m, v);  // the output uses the new one
    worst = std::max(worst, std::fabs((off[i].f_i - m) - on[i].f_i));
    // off: scale * P + std0^2 (no tracking: the prior's variance); on: scale * P + v.
    worst_var = std::max(worst_var, std::fabs((off[i].var_f_i - std0 * std0 + v) - on[i].var_f_i));
    last_m = m;
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_LT(worst_var, 1e-6);
  EXPECT_GT(std::fabs(last_m), 1.0) << "the test's 6 N offset is being tracked";
  // The scale multiplies the filter's own variance only: against scale 1, (var - std0^2) scales by 2.5.
  SystemConfig c1 = OffsetSession::config(false, 6.0, 2), c2 = c1;
  configure(c2);
  c1.calibration.session_offset_std_n = c2.calibration.session_offset_std_n;
  c1.calibration.force_variance_scale = 1.0;
  agnostic::Estimator<double> e1(agnostic_config(c1, dt)), e2(agnostic_config(c2, dt));
  plant_sim::Simulation sim(plant_sim::simulation_params(c1));
  for (int k = 0; k < 2000; ++k) {
    const auto m = sim.measure();
    agnostic::Output<double> o1{}, o2{};
    e1.step({m.x_r, m.xd_r, m.xdd_r, m.f_r, m.x_h, m.xd_h, m.xdd_h}, o1);
    e2.step({m.x_r, m.xd_r, m.xdd_r, m.f_r, m.x_h, m.xd_h, m.xdd_h}, o2);
    ASSERT_EQ(o1.f_i, o2.f_i);
    ASSERT_NEAR(o2.var_f_i - std0 * std0, scale * (o1.var_f_i - std0 * std0), 1e-9 * o2.var_f_i);
    sim.advance(0.0);
  }
}

TEST(AgnosticOffset, AStudentPriorLetsAnOffsetFarOutsideItsSessionsThroughNearTheExactPosterior) {
  // At rest with a steady 10 N and mean_n = 0: r is about 10 N, far outside a 1.5 N prior (as a
  // session unlike the few the std came from). A Gaussian prior holds the offset to
  // 10 W / (W + noise / std^2); the t prior of 3 dof learns most of it, and its one variational
  // step per sample ends near the exact posterior mean of the t prior times the evidence
  // N(mean; x, noise / W), integrated here by quadrature (the approximation's error in this
  // unimodal case is a few per cent; 5 % is held).
  SystemConfig c = tracking_rest_config();
  c.calibration.session_offset_std_n = 1.5;
  c.calibration.offset_forget_s = 600.0;
  SystemConfig t = c;
  t.calibration.session_offset_dof = 3.0;
  TareBench gauss(c), student(t);
  (void)gauss.steps(5000 * 40);
  (void)student.steps(5000 * 40);
  const double w = student.est.offset().weight_s, r = student.est.offset().mean_n, noise = 60.0, s = 1.5;
  ASSERT_NEAR(gauss.est.offset().mean_n, r, 1e-12) << "the evidence does not depend on the prior";
  EXPECT_NEAR(gauss.est.tracked_offset_n(), r * w / (w + noise / (s * s)), 1e-9);
  double num = 0.0, den = 0.0;
  const double h = 1e-3;
  for (double x = -60.0; x <= 60.0; x += h) {
    const double prior = std::pow(1.0 + x * x / (3.0 * s * s), -2.0);
    const double density = prior * std::exp(-0.5 * (x - r) * (x - r) * w / noise);
    num += x * density;
    den += density;
  }
  const double exact = num / den;
  EXPECT_GT(exact, gauss.est.tracked_offset_n() + 2.0) << "the case is one where the prior matters";
  EXPECT_NEAR(student.est.tracked_offset_n(), exact, 0.05 * exact);
}

TEST(AgnosticOffset, OffTheEstimateIsTheUntrackedOneExactly) {
  SystemConfig c = TareBench::config();
  c.calibration.interaction_mean_n = 4.0;
  c.calibration.interaction_noise_n2_s = 60.0;
  TareBench with_fields(c), plain;
  for (int k = 0; k < 3000; ++k) {
    const auto a = with_fields.step(0.001 * std::sin(k * 0.01), 10.0 + std::sin(k * 0.003));
    const auto b = plain.step(0.001 * std::sin(k * 0.01), 10.0 + std::sin(k * 0.003));
    ASSERT_EQ(a.f_i, b.f_i);
    ASSERT_EQ(a.var_f_i, b.var_f_i);
  }
}

}  // namespace
}  // namespace lucid::estimator

// The float build (the MCU's Scalar) of the whole model compiles with the project's warnings.
template class lucid::estimator::agnostic::Estimator<float>;
