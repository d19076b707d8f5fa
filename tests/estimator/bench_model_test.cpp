// SPDX-License-Identifier: MIT
// The estimator's bench model against the plant simulator's independent implementation of the
// same physics: A x + B u and the measurement rows (including the acceleration feed-through)
// must equal the plant's derivative and outputs.
#include "lucid/estimator/bench_model.hpp"

#include <gtest/gtest.h>

#include <random>

#include "lucid/plant_sim/two_mass_plant.hpp"

namespace lucid::estimator {
namespace {

TEST(BenchModel, ContinuousModelEqualsPlantPhysics) {
  const bench::Physical<double> p{16.0, 8.9, 7000.0, 175.0, 4.0};
  const bench::Noise<double> n{1e-6, 1e-3, 0.05, 0.5, 50.0, 0.02};
  const auto m = bench::continuous(p, n);
  plant_sim::PlantParams pp;
  pp.robot_mass_kg = p.robot_mass_kg;
  pp.human_mass_kg = p.human_mass_kg;
  pp.stiffness_n_per_m = p.stiffness_n_per_m;
  pp.damping_n_s_per_m = p.damping_n_s_per_m;
  pp.robot_friction_n_s_per_m = p.robot_friction_n_s_per_m;
  pp.force_limit_n = 1e9;
  const plant_sim::TwoMassPlant plant(pp);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ud(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const plant_sim::PlantState s{0.01 * ud(rng), ud(rng), 0.01 * ud(rng), ud(rng), 0.0, 0.0};
    const double f_r = 100.0 * ud(rng), f_h = 50.0 * ud(rng);
    Eigen::Matrix<double, 5, 1> x;
    x << s.x_r, s.xd_r, s.x_h, s.xd_h, f_h;
    Eigen::Matrix<double, 1, 1> u;
    u << f_r;
    const Eigen::Matrix<double, 5, 1> dx = m.a * x + m.b * u;
    const auto d = plant.derivative(s, f_r, f_h);
    const auto o = plant.outputs(s, f_r, f_h);
    EXPECT_NEAR(dx(bench::kXr), d.x_r, 1e-12);
    EXPECT_NEAR(dx(bench::kXdR), d.xd_r, 1e-10);
    EXPECT_NEAR(dx(bench::kXh), d.x_h, 1e-12);
    EXPECT_NEAR(dx(bench::kXdH), d.xd_h, 1e-10);
    EXPECT_EQ(dx(bench::kFh), 0.0);
    const Eigen::Matrix<double, 7, 1> z = m.c * x + m.d * u;
    EXPECT_NEAR(z(bench::kRowXddR), o.xdd_r, 1e-10);  // needs the feed-through D
    EXPECT_NEAR(z(bench::kRowXddH), o.xdd_h, 1e-10);
    EXPECT_NEAR(z(bench::kRowFi), o.f_i, 1e-9);
    EXPECT_EQ(z(bench::kRowXr), s.x_r);
  }
  EXPECT_DOUBLE_EQ(m.d(bench::kRowXddR, 0), 1.0 / 16.0);
}

}  // namespace
}  // namespace lucid::estimator
