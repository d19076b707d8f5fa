// SPDX-License-Identifier: MIT
// The plant against physics: energy conservation, the analytic natural frequencies, RK4's
// fourth-order convergence, the actuator's step response.
#include "lucid/plant_sim/two_mass_plant.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "undamped_plant.hpp"

namespace lucid::plant_sim {
namespace {

using testing::undamped;

const auto kNoForce = [](double) { return 0.0; };

TEST(TwoMassPlant, UndampedSystemConservesEnergy) {
  const TwoMassPlant plant(undamped());
  PlantState s;
  s.x_r = 0.003;
  s.xd_h = 0.2;
  const double e0 = plant.energy(s);
  double t = 0.0;
  const double dt = 2e-4;
  for (int k = 0; k < 50000; ++k, t += dt) s = plant.tick(s, t, dt, 4, 0.0, kNoForce);
  EXPECT_NEAR(plant.energy(s) / e0, 1.0, 1e-9);
}

// Mean period between upward zero crossings of x_r - x_h.
double measured_frequency_hz(const TwoMassPlant& plant, PlantState s, double seconds) {
  const double dt = 1e-4;
  std::vector<double> crossings;
  double prev = s.x_r - s.x_h;
  for (int k = 1; k * dt < seconds; ++k) {
    s = plant.tick(s, (k - 1) * dt, dt, 1, 0.0, kNoForce);
    const double u = s.x_r - s.x_h;
    if (prev < 0.0 && u >= 0.0) crossings.push_back((k - 1) * dt + dt * (-prev) / (u - prev));
    prev = u;
  }
  return static_cast<double>(crossings.size() - 1) / (crossings.back() - crossings.front());
}

TEST(TwoMassPlant, RelativeModeFrequencyIsAnalytic) {
  const auto p = undamped();
  const TwoMassPlant plant(p);
  PlantState s;
  s.x_r = 0.001;
  const double expected = std::sqrt(p.stiffness_n_per_m * (1 / p.robot_mass_kg + 1 / p.human_mass_kg)) / (2 * M_PI);
  EXPECT_NEAR(measured_frequency_hz(plant, s, 3.0), expected, 1e-4 * expected);
}

TEST(TwoMassPlant, HeavyHumanLimitGivesSqrtKOverMr) {
  // The linear-coupling limit of thesis eq. 2.4: a robot on a spring to an immovable human
  // oscillates at sqrt(K/m_r).
  auto p = undamped();
  p.human_mass_kg = 1e9;
  const TwoMassPlant plant(p);
  PlantState s;
  s.x_r = 0.001;
  const double expected = std::sqrt(p.stiffness_n_per_m / p.robot_mass_kg) / (2 * M_PI);
  EXPECT_NEAR(measured_frequency_hz(plant, s, 3.0), expected, 1e-4 * expected);
}

TEST(TwoMassPlant, Rk4ConvergesAtFourthOrder) {
  const TwoMassPlant plant(undamped());
  PlantState s0;
  s0.x_r = 0.002;
  const auto f_h = [](double t) { return 20.0 * std::sin(7.0 * t); };
  const auto run = [&](int substeps) {
    PlantState s = s0;
    for (int k = 0; k < 1000; ++k) s = plant.tick(s, k * 1e-3, 1e-3, substeps, 5.0, f_h);
    return s.x_r;
  };
  const double reference = run(64);
  const double e1 = std::fabs(run(1) - reference);
  const double e2 = std::fabs(run(2) - reference);
  EXPECT_GT(e1 / e2, 12.0);  // 2^4 = 16 for a 4th-order method
  EXPECT_LT(e1 / e2, 20.0);
}

TEST(TwoMassPlant, ActuatorTracksASaturatedStep) {
  PlantParams p;
  p.actuator_bandwidth_hz = 100.0;
  p.actuator_damping_ratio = 1.0;
  p.force_limit_n = 250.0;
  p.human_mass_kg = 1e9;
  p.stiffness_n_per_m = 1e9;  // robot held in place: only the actuator moves
  const TwoMassPlant plant(p);
  PlantState s;
  for (int k = 0; k < 1000; ++k) s = plant.tick(s, k * 1e-4, 1e-4, 1, 1000.0, kNoForce);
  EXPECT_NEAR(s.f_a, 250.0, 1e-3);  // settles at the limit, not at the command
  // Critically damped 2nd order: f(t) = F (1 - (1 + w t) e^{-w t}).
  PlantState s2;
  const double w = 2 * M_PI * 100.0, t = 0.004;
  for (int k = 0; k < 40; ++k) s2 = plant.tick(s2, k * 1e-4, 1e-4, 1, 100.0, kNoForce);
  EXPECT_NEAR(s2.f_a, 100.0 * (1 - (1 + w * t) * std::exp(-w * t)), 1e-3);
}

TEST(TwoMassPlant, SumOfSinesIsTheConfiguredProfile) {
  const double a[] = {2.0, 3.0}, f[] = {1.0, 2.0}, ph[] = {0.5, -1.0};
  const SumOfSines s(1.5, a, f, ph, 2);
  const double t = 0.37;
  EXPECT_DOUBLE_EQ(s(t), 1.5 + 2.0 * std::sin(2 * M_PI * 1.0 * t + 0.5) + 3.0 * std::sin(2 * M_PI * 2.0 * t - 1.0));
}

// The walk that replaces sine calls over a tick's sub-steps (Simulation::advance) against the
// direct sum, and the plant stepped with it against tick() with the function.
TEST(SumOfSines, AWalkGivesTheDirectValuesAtEveryHalfSubStep) {
  const double amplitudes[] = {30.0, 12.0, 5.0}, frequencies[] = {0.5, 1.3, 2.9}, phases[] = {0.3, -1.0, 2.0};
  const SumOfSines f(1.5, amplitudes, frequencies, phases, 3);
  const double step = 0.5 * 2e-4 / 4;  // half a sub-step at 5 kHz, 4 sub-steps
  const SumOfSines::Rotation r = f.rotation(step);
  double worst = 0.0;
  for (const double t0 : {0.0, 0.37, 12.5, 599.8}) {  // also late in a 10-minute run
    SumOfSines::Phase phase = f.phase_at(t0);
    // 8000 rotations: the 1000 ticks Simulation walks before it starts again from phase_at().
    for (int j = 0; j <= 8000; ++j) {
      worst = std::max(worst, std::fabs(f.value(phase) - f(t0 + j * step)));
      f.rotate(phase, r);
    }
  }
  // The direct sum rounds its own arguments: at t = 600 s, omega t = 1.1e4 rad has an ulp of
  // 1.8e-12 rad, and 47 N of amplitudes turn a few of those into ~1e-11 N; the 8000 rotations
  // add a few ulp each.
  EXPECT_LT(worst, 1e-10);
  EXPECT_GT(worst, 0.0) << "the walk is not computed as the direct sum: this checks nothing";
}

TEST(TwoMassPlant, TickSampledEqualsTickWithTheFunction) {
  const double amplitudes[] = {30.0, 12.0}, frequencies[] = {0.5, 3.1}, phases[] = {0.0, 1.0};
  const SumOfSines f(0.0, amplitudes, frequencies, phases, 2);
  PlantParams p;
  p.actuator_bandwidth_hz = 100.0;
  const TwoMassPlant plant(p);
  const double dt = 2e-4;
  const int substeps = 4;
  PlantState direct, sampled;
  double f_h[2 * substeps + 1];
  for (int k = 0; k < 5000; ++k) {
    direct = plant.tick(direct, k * dt, dt, substeps, 40.0 * std::sin(k * 1e-3), f);
    for (int j = 0; j <= 2 * substeps; ++j) f_h[j] = f(k * dt + j * 0.5 * dt / substeps);
    sampled = plant.tick_sampled(sampled, dt, substeps, 40.0 * std::sin(k * 1e-3), f_h);
  }
  // The same arithmetic on the same values, but for the rounding of the sample times.
  EXPECT_NEAR(sampled.x_r, direct.x_r, 1e-12 * (1.0 + std::fabs(direct.x_r)));
  EXPECT_NEAR(sampled.xd_h, direct.xd_h, 1e-11 * (1.0 + std::fabs(direct.xd_h)));
  EXPECT_NEAR(sampled.f_a, direct.f_a, 1e-9 * (1.0 + std::fabs(direct.f_a)));
  EXPECT_GT(std::fabs(direct.x_r), 1e-4) << "the plant did not move: this compares nothing";
}

}  // namespace
}  // namespace lucid::plant_sim
