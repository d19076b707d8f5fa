// SPDX-License-Identifier: MIT
// The thesis's qualitative controller results (§3.3, Figs. 3.21-3.26) as assertions, on the
// in-process closed loop (plant + estimator + supervisor, the estimated force in the loop).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "lucid/controller/stability.hpp"
#include "lucid/tools/closed_loop.hpp"

namespace lucid::tools {
namespace {

constexpr double kPreloadN = 20.0;

/// No human force, a spring preload at t = 0 (thesis: "an initial spring compression").
SystemConfig preload(const std::string& mode, double seconds) {
  SystemConfig c;
  c.controller.mode = mode;
  c.plant_sim.duration_s = seconds;
  c.plant_sim.initial_force_n = kPreloadN;
  c.human_force.amplitudes_n = {0.0};
  c.human_force.frequencies_hz = {1.0};
  c.human_force.phases_rad = {0.0};
  return c;
}

std::vector<TickRecord> trajectory(const SystemConfig& c) {
  std::vector<TickRecord> out;
  (void)run_closed_loop(c, [&](const TickRecord& r) { out.push_back(r); });
  return out;
}

/// |DFT| of f_i over t in [t0, t1] at frequency f (Hann window).
double dft_magnitude(const std::vector<TickRecord>& tr, double t0, double t1, double f_hz) {
  double re = 0.0, im = 0.0;
  for (const auto& r : tr) {
    if (r.t_s < t0 || r.t_s > t1) continue;
    const double w = 0.5 - 0.5 * std::cos(2.0 * M_PI * (r.t_s - t0) / (t1 - t0));
    re += w * r.f_i * std::cos(2.0 * M_PI * f_hz * r.t_s);
    im += w * r.f_i * std::sin(2.0 * M_PI * f_hz * r.t_s);
  }
  return std::hypot(re, im);
}

double mean_f_i(const std::vector<TickRecord>& tr, double t0, double t1) {
  double sum = 0.0;
  int n = 0;
  for (const auto& r : tr) {
    if (r.t_s >= t0 && r.t_s <= t1) {
      sum += r.f_i;
      ++n;
    }
  }
  return sum / n;
}

TEST(ThesisClosedLoop, FeedforwardAloneLeavesTheSpringOscillationAtSqrtKOverMr) {
  // Fig. 3.21 / eq. 2.4c: with FF only the error obeys m_r e'' + c e' + K e = 0. Undamped strap
  // (the thesis's model) so the oscillation persists; the passive two-mass mode would be at
  // sqrt(K (1/m_r + 1/m_h)) = 6.7 Hz instead.
  SystemConfig c = preload("ff", 3.0);
  c.coupling.damping_n_s_per_m = 0.0;
  const auto tr = trajectory(c);
  double best_f = 0.0, best = 0.0;
  for (double f = 0.5; f <= 15.0; f += 0.01) {
    const double m = dft_magnitude(tr, 0.5, 3.0, f);
    if (m > best) {
      best = m;
      best_f = f;
    }
  }
  const double expected_hz = std::sqrt(c.coupling.stiffness_n_per_m / c.robot.mass_kg) / (2.0 * M_PI);
  EXPECT_NEAR(best_f, expected_hz, 0.1) << "spectral peak";
  double late_max = 0.0;
  for (const auto& r : tr) {
    if (r.t_s > 2.5) late_max = std::max(late_max, std::fabs(r.f_i));
  }
  EXPECT_GT(late_max, 0.3 * kPreloadN) << "FF does not remove the oscillation";
}

struct StepResponse {
  double settling_s;  ///< last time |f_i| > 5 % of the preload
  double overshoot;   ///< largest f_i of the opposite sign, fraction of the preload
};

StepResponse step_response(const std::vector<TickRecord>& tr) {
  StepResponse s{0.0, 0.0};
  for (const auto& r : tr) {
    if (std::fabs(r.f_i) > 0.05 * kPreloadN) s.settling_s = r.t_s;
    s.overshoot = std::max(s.overshoot, -r.f_i / kPreloadN);
  }
  return s;
}

TEST(ThesisClosedLoop, FullControllerRemovesThePreloadQuicklyWithTheTunedGains) {
  // The configured (tuned) gains, and the thesis's eq. 2.8 tuning from K_pf = 1.
  SystemConfig tuned = preload("full", 1.5);
  const auto eq28 =
      controller::tune_critically_damped(tuned.robot.mass_kg, tuned.coupling.stiffness_n_per_m, "kp_force", 1.0);
  ASSERT_TRUE(eq28.error.empty());
  SystemConfig thesis = tuned;
  thesis.controller.kp_acc_kg = eq28.gains.kp_acc_kg;
  thesis.controller.ki_acc_n_s_per_m = eq28.gains.ki_acc_n_s_per_m;
  thesis.controller.kp_force = eq28.gains.kp_force;
  thesis.controller.kd_force_s = eq28.gains.kd_force_s;
  // The undamped strap of the FF ringing case above: the full controller removes that too, with
  // eq. 2.8's gains (the defaults count on the bench strap's damping: with c = 0 their
  // zeta is 0.17, and `lucid tune` says so).
  SystemConfig undamped = thesis;
  undamped.coupling.damping_n_s_per_m = 0.0;
  for (const auto* c : {&tuned, &thesis, &undamped}) {
    const auto s = step_response(trajectory(*c));
    EXPECT_LT(s.settling_s, 0.5) << "K_pf " << c->controller.kp_force << ", c " << c->coupling.damping_n_s_per_m;
    EXPECT_LT(s.overshoot, 0.15) << "K_pf " << c->controller.kp_force << ", c " << c->coupling.damping_n_s_per_m;
  }
  // Feedforward alone does not settle at all (the case above, now with the strap's damping it
  // still rings well past 0.5 s).
  EXPECT_GT(step_response(trajectory(preload("ff", 1.5))).settling_s, 0.5);
}

TEST(ThesisClosedLoop, AccelerationFeedbackCannotSeeAPreloadAtRest) {
  // §2.2.3: "starting from rest with an initial spring compression ... the acceleration
  // controller will not see [it]". At rest means held: the human holds still against the
  // strap and the robot's friction (40 N > the 20 N preload) keeps it from moving, so
  // accelerations and velocity errors are zero and FF + acc commands nothing. Force feedback
  // sees the force and pushes the robot loose (against the friction it ends at F_c / (1 + K_pf)).
  const auto held = [](const std::string& mode) {
    SystemConfig c = preload(mode, 2.0);
    c.human_force.offset_n = -kPreloadN;  // the human holds against the strap
    c.robot.coulomb_friction_n = 40.0;
    return c;
  };
  const double acc = mean_f_i(trajectory(held("ff_acc")), 1.5, 2.0);
  const double full = mean_f_i(trajectory(held("full")), 1.5, 2.0);
  EXPECT_GT(acc, 0.9 * kPreloadN) << "FF + acc leaves the preload";
  EXPECT_LT(full, 0.5 * kPreloadN) << "force feedback removes most of it";
  EXPECT_NEAR(full, 40.0 / (1.0 + held("full").controller.kp_force), 1.5);
}

double ratio(const SystemConfig& base) {
  SystemConfig passive = base;
  passive.controller.mode = "disabled";
  SystemConfig full = base;
  full.controller.mode = "full";
  return run_closed_loop(full).rms_f_i_n / run_closed_loop(passive).rms_f_i_n;
}

SystemConfig nominal(double seconds = 4.0) {
  SystemConfig c;
  c.plant_sim.duration_s = seconds;
  return c;
}

TEST(ThesisClosedLoop, MeasurementDelayDegradesTransparency) {
  // Fig. 3.26: up to 1 ms close to ideal, 10 ms clearly worse.
  const double ideal = ratio(nominal());
  SystemConfig one_ms = nominal(), ten_ms = nominal();
  one_ms.sensors.delay_s = 0.001;
  ten_ms.sensors.delay_s = 0.010;
  const double r1 = ratio(one_ms), r10 = ratio(ten_ms);
  EXPECT_LT(r1, 2.0 * ideal) << ideal << " " << r1;
  EXPECT_GT(r10, 3.0 * ideal) << ideal << " " << r10;
  EXPECT_GT(r10, r1);
}

TEST(ThesisClosedLoop, SlowActuatorDegradesTransparency) {
  // Fig. 3.22: a fast actuator is almost ideal, under ~75 Hz it degrades.
  const double ideal = ratio(nominal());
  SystemConfig fast = nominal(), slow = nominal();
  fast.actuator.bandwidth_hz = 100.0;
  slow.actuator.bandwidth_hz = 30.0;
  const double r100 = ratio(fast), r30 = ratio(slow);
  EXPECT_GT(r30, 1.5 * r100) << r100 << " " << r30;
  EXPECT_GT(r100, ideal);
  EXPECT_LT(r100, 0.03);
}

TEST(ThesisClosedLoop, SaturationWithAHeavyRobotLimitsTransparency) {
  // Fig. 3.23: with m_r >> m_h the feedforward alone asks for m_r xdd_h, beyond ±250 N.
  SystemConfig heavy = nominal();
  heavy.robot.mass_kg = 160.0;
  heavy.controller.mode = "full";
  int64_t over = 0;
  const auto limited = run_closed_loop(heavy, [&](const TickRecord& r) {
    if (std::fabs(r.f_r) > heavy.actuator.force_limit_n) ++over;
  });
  SystemConfig unlimited = heavy;
  unlimited.actuator.force_limit_n = 1e5;
  const auto free = run_closed_loop(unlimited);
  EXPECT_EQ(over, 0);
  EXPECT_GT(limited.saturated, 1000);
  EXPECT_EQ(free.saturated, 0);
  EXPECT_GT(limited.rms_f_i_n, 3.0 * free.rms_f_i_n);
  // Same masses, same limit: no saturation (the nominal bench).
  EXPECT_EQ(run_closed_loop(nominal()).saturated, 0);
}

}  // namespace
}  // namespace lucid::tools
