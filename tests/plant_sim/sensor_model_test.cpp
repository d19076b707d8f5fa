// SPDX-License-Identifier: MIT
#include "lucid/plant_sim/sensor_model.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace lucid::plant_sim {
namespace {

TrueSignals signals(double x) { return {x, 0.1, 1.0, 5.0, x - 0.001, 0.1, 2.0, 10.0}; }

TEST(SensorModel, ImuIsFreshAtItsOwnRate) {
  SensorParams p;
  SensorModel m(p);
  int fresh = 0;
  for (int k = 0; k < 5000; ++k) {
    const auto s = m.measure(signals(0.0));
    if (s.fresh & sensor_bit::kXddR) ++fresh;
    EXPECT_TRUE(s.fresh & sensor_bit::kXr);  // encoders every tick
  }
  EXPECT_EQ(fresh, 400);  // 400 Hz IMU under a 5 kHz loop, 1 s
}

TEST(SensorModel, HeldImuValueBetweenSamples) {
  SensorParams p;
  SensorModel m(p);
  const auto first = m.measure(signals(0.0));
  const auto second = m.measure(signals(0.0));
  EXPECT_FALSE(second.fresh & sensor_bit::kXddR);
  EXPECT_EQ(first.xdd_r, second.xdd_r);
}

TEST(SensorModel, EncoderQuantises) {
  SensorParams p;
  p.encoder_resolution_m = 1e-4;
  SensorModel m(p);
  const auto s = m.measure(signals(0.12345678));
  EXPECT_NEAR(s.x_r, 0.1235, 1e-12);
}

TEST(SensorModel, SameSeedSameNoiseOtherSeedOtherNoise) {
  SensorParams p;
  SensorModel a(p), b(p);
  p.seed = 2;
  SensorModel c(p);
  bool differs = false;
  for (int k = 0; k < 100; ++k) {
    const auto sa = a.measure(signals(0.0));
    const auto sb = b.measure(signals(0.0));
    const auto sc = c.measure(signals(0.0));
    EXPECT_EQ(sa.xd_r, sb.xd_r);
    EXPECT_EQ(sa.f_i, sb.f_i);
    differs = differs || sa.xd_r != sc.xd_r;
  }
  EXPECT_TRUE(differs);
}

TEST(SensorModel, NoiseHasTheConfiguredStd) {
  SensorParams p;
  p.force_noise_n = 0.5;
  SensorModel m(p);
  double s2 = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double e = m.measure(signals(0.0)).f_i - 10.0;
    s2 += e * e;
  }
  EXPECT_NEAR(std::sqrt(s2 / n), 0.5, 0.02);
}

TEST(SensorModel, TheImusNoiseHasItsStdOnEveryNewSampleAndIndependentAxes) {
  // The IMUs draw their noise only when they sample: each new sample has the std, the two
  // axes are independent, and the velocity noise drawn every tick is not reused for them.
  SensorParams p;
  p.acceleration_noise_m_per_s2 = 0.05;
  SensorModel m(p);
  double rr = 0.0, hh = 0.0, rh = 0.0, rv = 0.0, vv = 0.0;
  int fresh = 0;
  for (int k = 0; k < 250000; ++k) {
    const Measured s = m.measure(signals(0.0));
    if ((s.fresh & sensor_bit::kXddR) == 0U) continue;
    const double er = s.xdd_r - 1.0, eh = s.xdd_h - 2.0, ev = s.xd_r - 0.1;
    rr += er * er;
    hh += eh * eh;
    rh += er * eh;
    rv += er * ev;
    vv += ev * ev;
    ++fresh;
  }
  ASSERT_EQ(fresh, 20000);  // 400 Hz under 5 kHz
  EXPECT_NEAR(std::sqrt(rr / fresh), 0.05, 0.002);
  EXPECT_NEAR(std::sqrt(hh / fresh), 0.05, 0.002);
  EXPECT_LT(std::fabs(rh / std::sqrt(rr * hh)), 0.03);
  EXPECT_LT(std::fabs(rv / std::sqrt(rr * vv)), 0.03);
}

TEST(SensorModel, DelayShiftsByWholeTicks) {
  SensorParams p;
  p.delay_s = 3.0 / p.loop_rate_hz;
  p.velocity_noise_m_per_s = 0.0;
  SensorModel m(p);
  EXPECT_EQ(m.delay_ticks(), 3U);
  for (int k = 0; k < 10; ++k) {
    const auto s = m.measure(signals(k * 1e-3));
    if (k < 3) {
      EXPECT_EQ(s.fresh, 0U) << k;  // nothing has arrived yet
    } else {
      EXPECT_NEAR(s.x_r, (k - 3) * 1e-3, 1e-9) << k;
    }
  }
}

TEST(SensorModel, PerChannelDelaysShiftOnlyTheirChannels) {
  SensorParams p;
  p.delay_s = 2.0 / p.loop_rate_hz;
  p.acceleration_delay_s = 5.0 / p.loop_rate_hz;  // the IMUs 5 ticks later still
  p.position_delay_s = 1.0 / p.loop_rate_hz;
  p.imu_rate_hz = p.loop_rate_hz;  // a fresh IMU sample every tick
  p.velocity_noise_m_per_s = 0.0;
  p.acceleration_noise_m_per_s2 = 0.0;
  p.encoder_resolution_m = 0.0;
  SensorModel m(p);
  for (int k = 0; k < 20; ++k) {
    TrueSignals t{k * 1.0, k * 10.0, k * 100.0, k * 1000.0, -k * 1.0, -k * 10.0, -k * 100.0, k * 0.5};
    const auto s = m.measure(t);
    if (k >= 3) {
      EXPECT_DOUBLE_EQ(s.x_r, k - 3.0) << k;  // 2 + 1 ticks
    }
    if (k >= 2) {
      EXPECT_DOUBLE_EQ(s.xd_r, (k - 2) * 10.0) << k;
      EXPECT_DOUBLE_EQ(s.f_r, (k - 2) * 1000.0) << k;  // the input: the common delay only
    }
    if (k >= 7) {
      EXPECT_DOUBLE_EQ(s.xdd_r, (k - 7) * 100.0) << k;  // 2 + 5 ticks
      EXPECT_DOUBLE_EQ(s.xdd_h, -(k - 7) * 100.0) << k;
      EXPECT_TRUE(s.fresh & sensor_bit::kXddR);
    } else if (k >= 2) {
      EXPECT_FALSE(s.fresh & sensor_bit::kXddR) << k;  // not yet arrived: not fresh
      EXPECT_TRUE(s.fresh & sensor_bit::kXdR) << k;
    }
  }
}

TEST(SensorModel, UnfittedSensorsAreInvalidAndNan) {
  SensorParams p;
  p.load_cell_fitted = false;
  p.human_sensors_fitted = false;
  SensorModel m(p);
  const auto s = m.measure(signals(0.0));
  EXPECT_FALSE(s.valid & sensor_bit::kFi);
  EXPECT_FALSE(s.valid & sensor_bit::kXh);
  EXPECT_FALSE(s.fresh & sensor_bit::kXh);
  EXPECT_TRUE(std::isnan(s.f_i));
  EXPECT_TRUE(std::isnan(s.x_h));
  EXPECT_TRUE(s.valid & sensor_bit::kXr);
}

}  // namespace
}  // namespace lucid::plant_sim
