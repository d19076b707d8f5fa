// SPDX-License-Identifier: MIT
// The linear plant's exact tick against analytic solutions (a free mass under a quadratic
// force, the undamped energy, the relative mode's eigenvalues) and against RK4 at a step so
// fine that its own error is far below the tolerance; and the Simulation with either.
#include "lucid/plant_sim/exact_tick.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <complex>
#include <vector>

#include "lucid/plant_sim/simulation.hpp"
#include "undamped_plant.hpp"

namespace lucid::plant_sim {
namespace {

constexpr double kDt = 2e-4;

using testing::undamped;

/// f_h at the tick's 2 substeps + 1 half-sub-step times.
template <typename F>
std::vector<double> samples(const F& f, double t0, int substeps) {
  std::vector<double> out;
  for (int j = 0; j <= 2 * substeps; ++j) out.push_back(f(t0 + j * 0.5 * kDt / substeps));
  return out;
}

TEST(ExactTick, AppliesToALinearPlantOnly) {
  PlantParams p;
  EXPECT_TRUE(ExactTick::applies(p));
  p.actuator_bandwidth_hz = 50.0;  // the actuator is linear too
  EXPECT_TRUE(ExactTick::applies(p));
  p.spring_shape = estimator::SpringShape::kCubic;
  EXPECT_FALSE(ExactTick::applies(p));
  p.spring_shape = estimator::SpringShape::kLinear;
  p.robot_coulomb_n = 5.0;
  EXPECT_FALSE(ExactTick::applies(p));
}

TEST(ExactTick, AFreeHumanMassUnderAQuadraticForceMovesExactlyAsTheIntegral) {
  // No strap: m_h xdd_h = a + b t + c t^2, so x_h(t) = x0 + v0 t + (a t^2/2 + b t^3/6 + c t^4/12) / m_h,
  // and the quadratic pieces interpolate this force without error.
  PlantParams p = undamped();
  p.stiffness_n_per_m = 0.0;
  const ExactTick tick(p, kDt, 2);
  const double a = 20.0, b = -300.0, c = 4000.0;
  const auto force = [&](double t) { return a + b * t + c * t * t; };
  PlantState s;
  s.x_h = 0.01;
  s.xd_h = -0.2;
  const int ticks = 500;
  for (int k = 0; k < ticks; ++k) s = tick.step(s, 0.0, samples(force, k * kDt, 2).data());
  const double t = ticks * kDt, m = p.human_mass_kg;
  const double x = 0.01 - 0.2 * t + (a * t * t / 2 + b * t * t * t / 6 + c * t * t * t * t / 12) / m;
  const double v = -0.2 + (a * t + b * t * t / 2 + c * t * t * t / 3) / m;
  EXPECT_NEAR(s.x_h, x, 1e-13);
  EXPECT_NEAR(s.xd_h, v, 1e-12);
  EXPECT_EQ(s.x_r, 0.0);  // nothing couples the robot
}

TEST(ExactTick, TheUndampedTwoMassModeKeepsItsEnergyAndItsAnalyticFrequency) {
  const PlantParams p = undamped();
  const ExactTick tick(p, kDt, 1);
  const TwoMassPlant plant(p);
  PlantState s;
  s.x_r = 0.003;
  s.xd_h = 0.2;
  const double e0 = plant.energy(s);
  const std::vector<double> none(3, 0.0);
  for (int k = 0; k < 500000; ++k) s = tick.step(s, 0.0, none.data());  // 100 s
  // Only rounding is left: a few ulp of |eigenvalue| per tick, 5e5 ticks.
  EXPECT_NEAR(plant.energy(s) / e0, 1.0, 1e-9);
  // The relative mode's pair of Phi's eigenvalues: on the unit circle, at its angle per tick.
  // (The rest are 1: the rigid-body mode, a Jordan block the solver resolves only to ~1e-10,
  // and the ideal actuator's two held states.)
  const Eigen::EigenSolver<ExactTick::Matrix> eig(tick.transition());
  const double omega = std::sqrt(p.stiffness_n_per_m * (1 / p.robot_mass_kg + 1 / p.human_mass_kg));
  int oscillating = 0;
  for (int i = 0; i < ExactTick::kStates; ++i) {
    const std::complex<double> l = eig.eigenvalues()(i);
    if (std::abs(std::arg(l)) < 1e-6) continue;
    ++oscillating;
    EXPECT_NEAR(std::abs(l), 1.0, 1e-12);
    EXPECT_NEAR(std::abs(std::arg(l)), omega * kDt, 1e-12 * omega * kDt);
  }
  EXPECT_EQ(oscillating, 2);
}

/// The exact tick and RK4 at 256 sub-steps a tick (truncation ~(omega h)^5, below 1e-15) over
/// one second of a varying command and force, with `p`'s actuator.
void expect_exact_equals_fine_rk4(const PlantParams& p, int substeps) {
  const double amplitudes[] = {30.0, 12.0, 5.0}, frequencies[] = {0.5, 1.3, 2.9}, phases[] = {0.3, -1.0, 2.0};
  const SumOfSines f(2.0, amplitudes, frequencies, phases, 3);
  const TwoMassPlant plant(p);
  const ExactTick tick(p, kDt, substeps);
  PlantState exact, fine;
  exact.x_r = fine.x_r = 0.002;
  double worst_x = 0.0, worst_v = 0.0, scale_x = 0.0, scale_v = 0.0;
  for (int k = 0; k < 5000; ++k) {
    const double f_cmd = 60.0 * std::sin(7.0 * k * kDt) + (k % 700 < 350 ? 20.0 : -20.0);  // steps too
    exact = tick.step(exact, plant.saturate(f_cmd), samples(f, k * kDt, substeps).data());
    fine = plant.tick(fine, k * kDt, kDt, 256, f_cmd, f);
    worst_x = std::max({worst_x, std::fabs(exact.x_r - fine.x_r), std::fabs(exact.x_h - fine.x_h)});
    worst_v = std::max({worst_v, std::fabs(exact.xd_r - fine.xd_r), std::fabs(exact.xd_h - fine.xd_h)});
    scale_x = std::max(scale_x, std::fabs(fine.x_r));
    scale_v = std::max(scale_v, std::fabs(fine.xd_r));
  }
  EXPECT_GT(scale_x, 1e-3) << "the plant did not move: this compares nothing";
  // What is left is f_h's interpolation: its third derivative (~4e4 N/s^3 here) times h^3.
  EXPECT_LT(worst_x, 1e-9 * scale_x);
  EXPECT_LT(worst_v, 1e-8 * scale_v);
  EXPECT_NEAR(exact.f_a, fine.f_a, 1e-7 * (1.0 + std::fabs(fine.f_a)));
}

TEST(ExactTick, EqualsAFineRk4WithAnIdealActuator) { expect_exact_equals_fine_rk4(PlantParams{}, 4); }

TEST(ExactTick, EqualsAFineRk4WithAFastActuatorAndOnePiecePerTick) {
  PlantParams p;
  p.actuator_bandwidth_hz = 300.0;
  p.robot_friction_n_s_per_m = 40.0;
  p.stiffness_n_per_m = 20000.0;
  expect_exact_equals_fine_rk4(p, 1);
}

TEST(Simulation, TheExactMapAndRk4GiveTheSameRunSaturationIncludedAndTheSameNoise) {
  SimulationParams p;
  const double amplitudes[] = {30.0, 12.0, 5.0}, frequencies[] = {0.5, 1.3, 2.9}, phases[] = {1.57, -1.57, 1.57};
  p.human_force = SumOfSines(0.0, amplitudes, frequencies, phases, 3);
  Simulation exact(p);
  p.exact_when_linear = false;
  Simulation rk4(p);
  ASSERT_TRUE(exact.exact());
  ASSERT_FALSE(rk4.exact());
  double worst = 0.0, scale = 0.0;
  for (int k = 0; k < 25000; ++k) {  // 5 s: past several re-anchorings of the human force's walk
    const Measured a = exact.measure(), b = rk4.measure();
    const TickTruth ta = exact.truth(), tb = rk4.truth();
    ASSERT_NEAR(ta.f_h, p.human_force(ta.t_s), 1e-10) << "tick " << k;
    ASSERT_NEAR(a.xd_r - ta.state.xd_r, b.xd_r - tb.state.xd_r, 1e-12) << "tick " << k;  // one noise
    ASSERT_NEAR(a.xdd_h - ta.out.xdd_h, b.xdd_h - tb.out.xdd_h, 1e-4) << "tick " << k;   // IMU: std 0.05
    worst = std::max(worst, std::fabs(ta.out.f_i - tb.out.f_i));
    scale = std::max(scale, std::fabs(tb.out.f_i));
    // A feedback, so an error would grow, and 0.1 s of a 600 N push the actuator saturates.
    const double f_cmd = 0.8 * tb.out.f_i + (k >= 10000 && k < 10500 ? 600.0 : 0.0);
    if (k == 10100) {
      EXPECT_EQ(ta.f_cmd, p.plant.force_limit_n);
    }
    exact.advance(f_cmd);
    rk4.advance(f_cmd);
  }
  EXPECT_GT(scale, 1.0);
  EXPECT_LT(worst, 1e-8 * scale);
}

TEST(Simulation, ANonlinearStrapIsSteppedByRk4) {
  SimulationParams p;
  p.plant.spring_shape = estimator::SpringShape::kCubic;
  EXPECT_FALSE(Simulation(p).exact());
}

}  // namespace
}  // namespace lucid::plant_sim
