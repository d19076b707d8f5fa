// SPDX-License-Identifier: MIT
// The EKF models against independent references: its Jacobians against finite differences,
// its fixed-parameter linear case against the exactly discretised linear filter, and the
// adaptive and nonlinear cases against the simulated truth (a stiffness error and a cubic
// strap the linear filter cannot follow).
#include "lucid/estimator/interaction_ekf.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "lucid/estimator/bench_setup.hpp"
#include "lucid/estimator/ekf_setup.hpp"
#include "lucid/plant_sim/sim_setup.hpp"

namespace lucid::estimator {
namespace {

using Ekf = ekf::Estimator<double>;

SystemConfig with_model(const std::string& model) {
  SystemConfig c;
  c.estimator.model = model;
  return c;
}

/// Slow parameter random walks: for identifying constant strap parameters accurately (the
/// defaults adapt faster, to follow a nonlinear strap's local tangent).
SystemConfig identifying(const std::string& model) {
  SystemConfig c = with_model(model);
  c.estimator.stiffness_scale_rate_std = 0.1;
  c.estimator.offset_rate_std_n = 1.0;
  return c;
}

TEST(InteractionEkf, JacobiansMatchFiniteDifferences) {
  SystemConfig c = with_model("nonlinear");
  c.estimator.spring_model = "cubic";
  const Ekf ekf(ekf_config(c));
  Ekf::Vec x;
  x << 0.004, 0.3, 0.001, -0.2, 12.0, 1.3, 150.0, 2.0;
  const double f_r = 17.0;
  Ekf::Row grad;
  (void)ekf.interaction(x, &grad);
  Eigen::Matrix<double, ekf::kRowCount, ekf::kStateSize> h;
  Eigen::Matrix<double, ekf::kRowCount, 1> z0;
  ekf.measure(x, f_r, z0, h);
  const Ekf::Mat f = ekf.jacobian(x);
  for (int i = 0; i < ekf::kStateSize; ++i) {
    const double step = 1e-6 * std::max(1.0, std::fabs(x(i)));
    Ekf::Vec xp = x, xm = x;
    xp(i) += step;
    xm(i) -= step;
    const double dfi = (ekf.interaction(xp, nullptr) - ekf.interaction(xm, nullptr)) / (2 * step);
    EXPECT_NEAR(grad(i), dfi, 1e-5 * std::max(1.0, std::fabs(dfi))) << "df_i/dx" << i;
    const Ekf::Vec dd = (ekf.derivative(xp, f_r) - ekf.derivative(xm, f_r)) / (2 * step);
    for (int r = 0; r < ekf::kStateSize; ++r) EXPECT_NEAR(f(r, i), dd(r), 1e-4 * std::max(1.0, std::fabs(dd(r))));
    Eigen::Matrix<double, ekf::kRowCount, 1> zp, zm;
    Eigen::Matrix<double, ekf::kRowCount, ekf::kStateSize> unused;
    ekf.measure(xp, f_r, zp, unused);
    ekf.measure(xm, f_r, zm, unused);
    const auto dz = ((zp - zm) / (2 * step)).eval();
    for (int r = 0; r < ekf::kRowCount; ++r) EXPECT_NEAR(h(r, i), dz(r), 1e-4 * std::max(1.0, std::fabs(dz(r))));
  }
}

struct Errors {
  double ekf_rmse = 0, linear_rmse = 0;
  ekf::Output<double> last{};
};

/// Runs the bench simulation (plant `plant_cfg`, passive robot driven by a sine so all
/// states move) through the EKF of `est_cfg` and the linear filter; RMSE over t >= 2 s.
Errors run(const SystemConfig& plant_cfg, const SystemConfig& est_cfg, double seconds = 10.0) {
  plant_sim::Simulation sim(plant_sim::simulation_params(plant_cfg));
  Ekf ekf(ekf_config(est_cfg));
  SystemConfig linear_cfg = est_cfg;
  linear_cfg.estimator.model = "bench_random_walk";
  bench::Estimator<double> linear(bench_config(linear_cfg));
  Errors e;
  double se = 0, sl = 0;
  int n = 0;
  const auto ticks = static_cast<int>(seconds * plant_cfg.loop.rate_hz);
  for (int k = 0; k < ticks; ++k) {
    const auto m = sim.measure();
    const auto truth = sim.truth();
    const bench::Sample<double> s{m.x_r, m.xd_r, m.xdd_r, m.f_r, m.x_h, m.xd_h, m.xdd_h, m.f_i, m.valid, m.fresh};
    ekf.step(s, e.last, 1);
    bench::Output<double> lo{};
    linear.step(s, lo, 1);
    if (truth.t_s >= 2.0) {
      se += (e.last.f_i - truth.out.f_i) * (e.last.f_i - truth.out.f_i);
      sl += (lo.f_i - truth.out.f_i) * (lo.f_i - truth.out.f_i);
      ++n;
    }
    sim.advance(20.0 * std::sin(2.0 * M_PI * 0.7 * truth.t_s));
  }
  e.ekf_rmse = std::sqrt(se / n);
  e.linear_rmse = std::sqrt(sl / n);
  // The figures the docs quote come from this line.
  std::printf("  EKF RMSE %.4f N, linear filter %.4f N; scale %.4f, damping %.1f N s/m, offset %.3f N\n", e.ekf_rmse,
              e.linear_rmse, e.last.scale, e.last.damping_n_s_per_m, e.last.offset_n);
  return e;
}

TEST(InteractionEkf, WithNothingAdaptingItIsTheLinearFilter) {
  SystemConfig c = with_model("bench_human_model");
  c.estimator.human_model_std_n = 1e6;  // the model row carries no weight: the plain linear filter
  const auto e = run(SystemConfig{}, c, 6.0);
  EXPECT_LT(e.ekf_rmse, 0.2);
  // "Equals the linear filter's" (README, design.md): to the 4 printed digits, 0.05 %.
  std::printf("  EKF - linear RMSE: %.3g N\n", e.ekf_rmse - e.linear_rmse);
  EXPECT_NEAR(e.ekf_rmse, e.linear_rmse, 5e-4 * e.linear_rmse);
}

TEST(InteractionEkf, AdaptiveRecoversAStiffnessTwiceTheNominal) {
  SystemConfig plant;
  plant.coupling.stiffness_n_per_m = 2e4;
  const auto e = run(plant, identifying("adaptive"));
  EXPECT_NEAR(e.last.scale, 2.0, 0.1);
  EXPECT_LT(e.ekf_rmse, 0.5);
  EXPECT_GT(e.linear_rmse, 4.0 * e.ekf_rmse) << "the linear filter is hurt by the stiffness error";
}

TEST(InteractionEkf, AdaptiveLearnsUnmodelledDampingAndAnOffset) {
  SystemConfig plant;
  plant.coupling.damping_n_s_per_m = 400.0;
  SystemConfig est = identifying("adaptive");
  est.coupling.damping_n_s_per_m = 0.0;  // the model starts without damping
  const auto e = run(plant, est);
  EXPECT_NEAR(e.last.damping_n_s_per_m, 400.0, 60.0);
  EXPECT_NEAR(e.last.offset_n, 0.0, 1.0);
  EXPECT_LT(e.ekf_rmse, e.linear_rmse);
}

TEST(InteractionEkf, NonlinearFollowsACubicStrap) {
  SystemConfig plant;
  plant.coupling.spring = "cubic";
  SystemConfig est = with_model("nonlinear");
  est.estimator.spring_model = "cubic";
  const auto e = run(plant, est);
  EXPECT_LT(e.ekf_rmse, 0.5);
  EXPECT_GT(e.linear_rmse, 4.0 * e.ekf_rmse);
  EXPECT_NEAR(e.last.scale, 1.0, 0.1);
}

TEST(InteractionEkf, HumanModelRowPullsTheHumanForceToTheModel) {
  // A wrong model (offset 15 N) trusted to 0.5 N biases f_h towards it; ignored (1e6 N) it does not.
  SystemConfig trusted = with_model("bench_human_model");
  trusted.estimator.human_model_offset_n = 15.0;
  trusted.estimator.human_model_std_n = 0.5;
  SystemConfig ignored = trusted;
  ignored.estimator.human_model_std_n = 1e6;
  const auto t = run(SystemConfig{}, trusted, 4.0);
  const auto i = run(SystemConfig{}, ignored, 4.0);
  EXPECT_GT(t.ekf_rmse, 2.0 * i.ekf_rmse);
}

TEST(InteractionEkf, RejectsNonFiniteSamplesAndStaysFinite) {
  Ekf ekf(ekf_config(with_model("adaptive")));
  const uint32_t all = sensor_bit::kXr | sensor_bit::kXdR | sensor_bit::kXddR | sensor_bit::kFr | sensor_bit::kXh |
                       sensor_bit::kXdH | sensor_bit::kXddH;
  ekf::Output<double> out{};
  ekf.step({0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, all, all}, out, 1);
  ASSERT_TRUE(ekf.initialised());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  ekf.step({0.001, 0.0, nan, 0.0, 0.0, 0.0, std::numeric_limits<double>::infinity(), 0.0, all, all}, out, 1);
  EXPECT_TRUE(out.status & estimate_status::kRejectedSample);
  EXPECT_TRUE(std::isfinite(out.f_i));
  ekf.step({nan, 0.0, 0.0, nan, 0.0, 0.0, 0.0, 0.0, all, all}, out, 1);  // bad f_r: no update at all
  EXPECT_TRUE(out.status & estimate_status::kRejectedSample);
  EXPECT_TRUE(ekf.filter().state().allFinite());
}

}  // namespace
}  // namespace lucid::estimator
