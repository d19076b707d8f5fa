// SPDX-License-Identifier: MIT
// Stability verdicts and tuning against independent references: the quadratic's roots by
// hand, the discrete loop's eigenvalues against e^{s dt} of the continuous roots, and each
// verdict against the RK4 plant simulation (an "unstable" set really diverges, a "stable" one
// really settles).
#include "lucid/controller/stability.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <deque>
#include <random>

#include "lucid/plant_sim/sim_setup.hpp"

namespace lucid::controller {
namespace {

LoopModel nominal() {
  LoopModel m;
  m.robot_mass_kg = 16.0;
  m.human_mass_kg = 8.9;
  m.stiffness_n_per_m = 1e4;
  m.damping_n_s_per_m = 175.0;
  m.gains = {16.0, 0.0, 300.0, 1.0, 0.08};
  return m;
}

TEST(Stability, ContinuousPolynomialIsEq27bWithStrapDamping) {
  LoopModel m = nominal();
  m.damping_n_s_per_m = 0.0;  // eq. 2.7b exactly
  const auto v = continuous_verdict(m);
  EXPECT_DOUBLE_EQ(v.a2, 16.0 + 0.0);
  EXPECT_DOUBLE_EQ(v.a1, 1e4 * 0.08 + 300.0);
  EXPECT_DOUBLE_EQ(v.a0, 1e4 * 2.0);
  EXPECT_TRUE(v.stable);
  for (const auto& r : v.roots) {  // they solve the quadratic
    EXPECT_LT(std::abs(v.a2 * r * r + v.a1 * r + v.a0), 1e-6 * v.a0);
    EXPECT_LT(r.real(), 0.0);
  }
  // Feedforward alone, no damping: the undamped oscillation at sqrt(K/m_r) of eq. 2.4c.
  m.terms = {true, false, false};
  const auto ff = continuous_verdict(m);
  EXPECT_FALSE(ff.stable);
  EXPECT_NEAR(ff.natural_hz * 2.0 * M_PI, std::sqrt(1e4 / 16.0), 1e-9);
}

TEST(Stability, RouthHurwitzNamesTheFailingCoefficient) {
  LoopModel m = nominal();
  m.gains.kp_force = -1.5;
  auto v = continuous_verdict(m);
  EXPECT_FALSE(v.stable);
  EXPECT_NE(v.reason.find("a0"), std::string::npos) << v.reason;
  m = nominal();
  m.gains.kp_acc_kg = -40.0;  // a2 = 16 - 40 + 0.08 * 175 < 0
  v = continuous_verdict(m);
  EXPECT_FALSE(v.stable);
  EXPECT_NE(v.reason.find("a2"), std::string::npos) << v.reason;
}

TEST(Stability, DiscreteLoopEigenvaluesAreTheSampledContinuousRoots) {
  // Force feedback only (no one-tick acceleration loop), tiny dt: two eigenvalues equal
  // e^{s dt} of the continuous roots; the rest are the hold's and sit near 0.
  LoopModel m = nominal();
  m.terms = {true, false, true};
  m.dt_s = 1e-5;
  const auto cont = continuous_verdict(m);
  const Eigen::EigenSolver<Eigen::MatrixXd> es(discrete_loop(m).a + discrete_loop(m).b * discrete_loop(m).c);
  for (const auto& root : cont.roots) {
    const std::complex<double> expected = std::exp(root * m.dt_s);
    double best = 1e9;
    for (int i = 0; i < es.eigenvalues().size(); ++i) best = std::min(best, std::abs(es.eigenvalues()(i) - expected));
    EXPECT_LT(best, 2e-3 * std::abs(root) * m.dt_s) << root;
  }
}

TEST(Stability, DiscreteAgreesWithContinuousForFastSamplingAndNoDelay) {
  std::mt19937 rng(42);  // seeded
  std::uniform_real_distribution<double> kpf(-2.0, 4.0), kdf(-0.06, 0.06), kia(-200.0, 800.0), kpa(-10.0, 8.0);
  int agree = 0, total = 0, unstable = 0;
  for (int i = 0; i < 200; ++i) {
    LoopModel m = nominal();
    m.dt_s = 1e-5;
    m.gains = {16.0, kpa(rng), kia(rng), kpf(rng), kdf(rng)};
    const auto c = continuous_verdict(m);
    // Skip sets within 1 % of the boundary, where sampling may tip the verdict, and sets whose
    // one-tick loop (the sampled acceleration carries the previous command: pole at
    // -(K_pa + c K_df) / m_r) is fast: the continuous analysis cannot see that loop.
    if (std::fabs(c.a0) < 0.01 * 1e4 || std::fabs(c.a1) < 5.0 || std::fabs(c.a2) < 0.5) continue;
    if (std::fabs(m.gains.kp_acc_kg + m.damping_n_s_per_m * m.gains.kd_force_s) > 0.5 * m.robot_mass_kg) continue;
    ++total;
    unstable += c.stable ? 0 : 1;
    agree += (c.stable == discrete_stable(m)) ? 1 : 0;
  }
  EXPECT_GT(total, 100);
  EXPECT_GT(unstable, 20);  // both verdicts are exercised
  EXPECT_EQ(agree, total);
}

// The RK4 plant with the law on the true signals, read `delay_ticks` late; preload 20 N,
// no human force. Returns max |f_i| over the last 0.2 s of `seconds`.
double simulate_tail_force(const LoopModel& lm, double seconds) {
  SystemConfig c;
  c.human_force.amplitudes_n = {0.0};
  c.human_force.frequencies_hz = {1.0};
  c.human_force.phases_rad = {0.0};
  c.plant_sim.initial_force_n = 20.0;
  c.actuator.force_limit_n = 1e9;
  c.actuator.bandwidth_hz = lm.actuator_bandwidth_hz;
  c.actuator.damping_ratio = lm.actuator_damping_ratio;
  c.plant_sim.substeps = 8;
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  std::deque<Inputs<double>> line;
  const double k = c.coupling.stiffness_n_per_m, d = c.coupling.damping_n_s_per_m;
  const auto ticks = static_cast<int>(seconds / lm.dt_s);
  double tail = 0.0;
  for (int i = 0; i < ticks; ++i) {
    const auto t = sim.truth();
    const double fd_i = k * (t.state.xd_r - t.state.xd_h) + d * (t.out.xdd_r - t.out.xdd_h);
    line.push_back({t.out.xdd_h, t.out.xdd_r, t.state.xd_h, t.state.xd_r, t.out.f_i, fd_i, 0.0, 0.0});
    double f = 0.0;
    if (static_cast<int>(line.size()) > lm.delay_ticks) {
      f = compute(lm.gains, lm.terms, Limits<double>{1e9, 0.0}, line.front(), 0.0, lm.dt_s).f_r;
      line.pop_front();
    }
    if (i > ticks - static_cast<int>(0.2 / lm.dt_s)) tail = std::max(tail, std::fabs(t.out.f_i));
    if (!std::isfinite(t.out.f_i) || std::fabs(t.out.f_i) > 1e6) return 1e6;  // diverged
    sim.advance(f);
  }
  return tail;
}

struct Case {
  const char* name;
  LoopModel model;
};

TEST(Stability, VerdictsMatchThePlantSimulation) {
  std::vector<Case> cases;
  cases.push_back({"nominal", nominal()});
  LoopModel neg_kpf = nominal();
  neg_kpf.gains.kp_force = -1.5;  // Routh: a0 < 0
  cases.push_back({"kp_force -1.5", neg_kpf});
  LoopModel big_kpa = nominal();
  big_kpa.gains.kp_acc_kg = 24.0;  // continuous-stable; one-tick acceleration loop pole at -1.5
  cases.push_back({"kp_acc 1.5 m_r", big_kpa});
  LoopModel stiff_delay = nominal();
  stiff_delay.gains.kp_force = 16.0;  // continuous-stable; 10 ms late it is not
  stiff_delay.delay_ticks = 50;
  cases.push_back({"kp_force 16, 10 ms", stiff_delay});
  LoopModel stiff_less_late = stiff_delay;
  stiff_less_late.delay_ticks = 25;  // 5 ms: still stable
  cases.push_back({"kp_force 16, 5 ms", stiff_less_late});
  LoopModel c_kdf = nominal();
  c_kdf.gains.kd_force_s = 0.1;  // c K_df / m_r = 1.09: the one-tick loop
  cases.push_back({"kd_force 0.1", c_kdf});
  LoopModel actuator = nominal();
  actuator.actuator_bandwidth_hz = 30.0;
  cases.push_back({"30 Hz actuator", actuator});
  int unstable = 0;
  for (const auto& cs : cases) {
    const auto v = discrete_verdict(cs.model);
    const double tail = simulate_tail_force(cs.model, 3.0);
    unstable += v.stable ? 0 : 1;
    if (v.stable) {
      EXPECT_LT(tail, 0.5) << cs.name << ": stable verdict (rho " << v.spectral_radius << ") but |f_i| " << tail;
    } else {
      EXPECT_GT(tail, 100.0) << cs.name << ": unstable verdict (rho " << v.spectral_radius << ") but |f_i| " << tail;
    }
  }
  EXPECT_TRUE(continuous_verdict(big_kpa).stable);
  EXPECT_FALSE(discrete_verdict(big_kpa).stable);  // only the discrete analysis sees it
  EXPECT_TRUE(continuous_verdict(stiff_delay).stable);
  EXPECT_FALSE(discrete_verdict(stiff_delay).stable);
  EXPECT_GE(unstable, 3);
}

TEST(Stability, MarginsAreConsistentWithTheVerdicts) {
  const LoopModel m = nominal();
  const auto v = discrete_verdict(m);
  ASSERT_TRUE(v.stable);
  EXPECT_GT(v.gain_margin, 1.0);
  EXPECT_GT(v.delay_margin_ticks, 0);
  EXPECT_GT(v.phase_margin_deg, 0.0);
  // Just past the gain margin, and just past the delay margin, it is unstable; just inside, stable.
  if (std::isfinite(v.gain_margin)) {
    LoopModel scaled = m;
    const double a = v.gain_margin * 1.01;
    scaled.gains = {a * m.gains.robot_mass_kg, a * m.gains.kp_acc_kg, a * m.gains.ki_acc_n_s_per_m,
                    a * m.gains.kp_force, a * m.gains.kd_force_s};
    EXPECT_FALSE(discrete_verdict(scaled).stable);
  }
  LoopModel late = m;
  late.delay_ticks = m.delay_ticks + v.delay_margin_ticks;
  EXPECT_TRUE(discrete_verdict(late).stable);
  late.delay_ticks += 1;
  EXPECT_FALSE(discrete_verdict(late).stable);
}

TEST(Tune, CriticallyDampedGainsGiveADoubleRootForEachFeedbackAlone) {
  for (const char* free_gain : {"kp_force", "kd_force_s", "kp_acc_kg", "ki_acc_n_s_per_m"}) {
    const double value = std::string(free_gain) == "kp_force"     ? 1.0
                         : std::string(free_gain) == "kd_force_s" ? 0.1
                         : std::string(free_gain) == "kp_acc_kg"  ? 4.0
                                                                  : 900.0;
    const auto r = tune_critically_damped(16.0, 1e4, free_gain, value);
    ASSERT_TRUE(r.error.empty()) << r.error;
    const auto& g = r.gains;
    const double k = 1e4, m = 16.0;
    // eq. 2.8a (corrected), 2.8b, 2.8c.
    EXPECT_NEAR(k * k * g.kd_force_s * g.kd_force_s, 4.0 * k * m * (1.0 + g.kp_force), 1e-6 * k * m);
    EXPECT_NEAR(g.ki_acc_n_s_per_m * g.ki_acc_n_s_per_m, 4.0 * k * (m + g.kp_acc_kg), 1e-6 * k * m);
    EXPECT_NEAR(k * g.kd_force_s / (2.0 * m), g.ki_acc_n_s_per_m / (2.0 * (m + g.kp_acc_kg)), 1e-9 * k);
    EXPECT_NEAR(-k * g.kd_force_s / (2.0 * m), r.root_rad_per_s, 1e-9 * k);
  }
  EXPECT_FALSE(tune_critically_damped(16.0, 1e4, "kp_force", -2.0).error.empty());
  EXPECT_FALSE(tune_critically_damped(16.0, 1e4, "nonsense", 1.0).error.empty());
}

}  // namespace
}  // namespace lucid::controller
