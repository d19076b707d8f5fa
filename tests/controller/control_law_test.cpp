// SPDX-License-Identifier: MIT
// Each term of the control law by hand (thesis eqs. 2.3, 2.5, 2.6a), limits and fail-safe.
#include "lucid/controller/control_law.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace lucid::controller {
namespace {

const Gains<double> kGains{16.0, 2.0, 300.0, 1.5, 0.08};
const Limits<double> kWide{1e9, 0.0};
const Inputs<double> kIn{/*xdd_h=*/1.2, /*xdd_r=*/0.7,  /*xd_h=*/0.3,  /*xd_r=*/0.25,
                         /*f_i=*/4.0,   /*fd_i=*/-20.0, /*f_des=*/1.0, /*fd_des=*/2.0};

TEST(ControlLaw, FeedforwardIsRobotMassTimesHumanAcceleration) {
  const auto c = compute(kGains, Terms{true, false, false}, kWide, kIn, 0.0, 2e-4);
  EXPECT_DOUBLE_EQ(c.f_ff, 16.0 * 1.2);
  EXPECT_DOUBLE_EQ(c.f_fb_acc, 0.0);
  EXPECT_DOUBLE_EQ(c.f_fb_force, 0.0);
  EXPECT_DOUBLE_EQ(c.f_r, c.f_ff);
}

TEST(ControlLaw, AccelerationFeedbackIsPi) {
  const auto c = compute(kGains, Terms{false, true, false}, kWide, kIn, 0.0, 2e-4);
  EXPECT_DOUBLE_EQ(c.f_fb_acc, 2.0 * (1.2 - 0.7) + 300.0 * (0.3 - 0.25));
  EXPECT_DOUBLE_EQ(c.f_r, c.f_fb_acc);
}

TEST(ControlLaw, ForceFeedbackIsPdOnTheError) {
  const auto c = compute(kGains, Terms{false, false, true}, kWide, kIn, 0.0, 2e-4);
  EXPECT_DOUBLE_EQ(c.f_fb_force, 1.5 * (1.0 - 4.0) + 0.08 * (2.0 - -20.0));
  // Transparency (f_des = 0): a positive interaction force reduces the robot force.
  Inputs<double> in = kIn;
  in.f_des = in.fd_des = in.fd_i = 0.0;
  EXPECT_LT(compute(kGains, Terms{false, false, true}, kWide, in, 0.0, 2e-4).f_r, 0.0);
}

TEST(ControlLaw, AllTermsAddUp) {
  const auto c = compute(kGains, Terms{}, kWide, kIn, 0.0, 2e-4);
  EXPECT_DOUBLE_EQ(c.f_unlimited, c.f_ff + c.f_fb_acc + c.f_fb_force);
  EXPECT_DOUBLE_EQ(c.f_r, c.f_unlimited);
  EXPECT_EQ(c.flags, 0U);
}

TEST(ControlLaw, SaturatesAndFlags) {
  const Limits<double> lim{10.0, 0.0};
  const auto c = compute(kGains, Terms{true, false, false}, lim, kIn, 0.0, 2e-4);
  EXPECT_DOUBLE_EQ(c.f_r, 10.0);
  EXPECT_DOUBLE_EQ(c.f_ff, 16.0 * 1.2);  // the parts stay unclipped, for diagnosis
  EXPECT_TRUE(c.flags & flag::kSaturated);
  Inputs<double> in = kIn;
  in.xdd_h = -100.0;
  EXPECT_DOUBLE_EQ(compute(kGains, Terms{true, false, false}, lim, in, 0.0, 2e-4).f_r, -10.0);
}

TEST(ControlLaw, SlewRateLimitsTheStep) {
  const Limits<double> lim{1e9, 1000.0};  // 1000 N/s -> 0.2 N per 200 us tick
  const auto c = compute(kGains, Terms{true, false, false}, lim, kIn, 5.0, 2e-4);
  EXPECT_NEAR(c.f_r, 5.2, 1e-12);
  EXPECT_TRUE(c.flags & flag::kSlewLimited);
}

TEST(ControlLaw, AnyNonFiniteInputCommandsZeroForce) {
  for (int field = 0; field < 8; ++field) {
    Inputs<double> in = kIn;
    double* values[] = {&in.xdd_h, &in.xdd_r, &in.xd_h, &in.xd_r, &in.f_i, &in.fd_i, &in.f_des, &in.fd_des};
    *values[field] = field % 2 ? std::numeric_limits<double>::infinity() : std::nan("");
    const auto c = compute(kGains, Terms{}, kWide, in, 3.0, 2e-4);
    EXPECT_EQ(c.f_r, 0.0) << field;
    EXPECT_TRUE(c.flags & flag::kSafeStop) << field;
  }
  EXPECT_EQ(compute(kGains, Terms{}, kWide, kIn, std::nan(""), 2e-4).f_r, 0.0);
}

TEST(ControlLaw, ClosedLoopPolynomialMatchesEquation27b) {
  // Ideal plant with the human held still (x_h = const): f_i = K (x_r - x_h), the robot obeys
  // m_r xdd_r = f_r - f_i. With FF (xdd_h = 0), PI acceleration and PD force feedback the
  // interaction force follows (m_r + K_pa) s^2 + (K K_df + K_ia) s + K (1 + K_pf) = 0.
  const double K = 10000.0, m_r = 16.0;
  const Gains<double> g{m_r, 0.0, 300.0, 1.0, 0.08};
  const double dt = 1e-6;
  double x = 0.001, v = 0.0;         // robot; human at 0
  for (int k = 0; k < 20000; ++k) {  // 20 ms
    const double f_i = K * x;
    const double xdd = 0.0;  // previous acceleration is not needed with K_pa = 0
    const auto c = compute(g, Terms{}, kWide, {0.0, xdd, 0.0, v, f_i, K * v, 0.0, 0.0}, 0.0, dt);
    const double a = (c.f_r - f_i) / m_r;
    v += a * dt;
    x += v * dt;
  }
  // Analytic: 16 s^2 + 1100 s + 20000 has complex roots sigma ± i omega;
  // x(0) = x0, xd(0) = 0  ->  x(t) = x0 e^{sigma t} (cos(omega t) - sigma/omega sin(omega t)).
  const double a2 = m_r, a1 = K * 0.08 + 300.0, a0 = K * 2.0;
  const double disc = a1 * a1 - 4 * a2 * a0;
  ASSERT_LT(disc, 0.0);
  const double sigma = -a1 / (2 * a2), omega = std::sqrt(-disc) / (2 * a2);
  const double t = 0.02;
  const double expected = 0.001 * std::exp(sigma * t) * (std::cos(omega * t) - sigma / omega * std::sin(omega * t));
  EXPECT_NEAR(x, expected, 2e-7);
  EXPECT_GT(std::fabs(x - 0.001), 1e-4);  // the force really decayed: the check is not vacuous
}

}  // namespace
}  // namespace lucid::controller
