// SPDX-License-Identifier: MIT
// Heartbeat loss on the board: the supervisor, running the full law at 5 kHz, faults on the
// first tick without a heartbeat for board.heartbeat_timeout_s, and its force reaches zero
// within the fault ramp after that, monotonically, and stays there: zero force within
// heartbeat_timeout_s + fault_ramp_s of the host's last heartbeat (the bound of docs/SAFETY.md).
#include "lucid/board/heartbeat.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "lucid/controller/supervisor.hpp"

namespace lucid::board {
namespace {

using controller::Mode;
using controller::Reason;

constexpr double kRateHz = 5000.0;
constexpr double kHeartbeatTimeoutS = 0.02;   // board.heartbeat_timeout_s default
constexpr double kFaultRampS = 0.02;          // controller.fault_ramp_s default
constexpr int64_t kHeartbeatEveryTicks = 50;  // 100 Hz

TEST(HeartbeatWatchdog, ExpiresOnceAfterTheTimeoutAndNeverBeforeAFirstHeartbeat) {
  HeartbeatWatchdog w(100);
  for (int64_t t = 0; t < 1000; ++t) EXPECT_FALSE(w.expired(t));  // no host yet: nothing to lose
  w.heard(1000);
  EXPECT_TRUE(w.alive(1099));
  EXPECT_FALSE(w.expired(1099));
  EXPECT_FALSE(w.alive(1100));
  EXPECT_TRUE(w.expired(1100));
  EXPECT_FALSE(w.expired(1101));  // once per silence
  EXPECT_EQ(w.misses(), 1U);
  w.heard(2000);
  EXPECT_FALSE(w.expired(2050));
  EXPECT_TRUE(w.expired(2100));
  EXPECT_EQ(w.misses(), 2U);
  EXPECT_EQ(HeartbeatWatchdog(0).timeout_ticks(), 1);
}

controller::TickInput<float> healthy() {
  controller::TickInput<float> in{};
  in.estimate_inputs = {1.0F, 1.0F, 0.2F, 0.1F, 5.0F, 0.0F, 0.0F, 0.0F};
  in.sensor_inputs = in.estimate_inputs;
  in.sensor_signals_fitted = true;
  in.estimate = controller::EstimateHealth::kOk;
  return in;
}

TEST(Heartbeat, LossFaultsAndTheForceIsZeroWithinTimeoutPlusFaultRamp) {
  const float dt = static_cast<float>(1.0 / kRateHz);
  controller::SupervisorConfig<float> c{};
  c.gains = {16.0F, 0.0F, 300.0F, 1.0F, 0.08F};  // with healthy(): 16 + 30 - 5 = 41 N
  c.stable_modes =
      controller::mode_bit(Mode::kFF) | controller::mode_bit(Mode::kFFAcc) | controller::mode_bit(Mode::kFull);
  c.limits = {250.0F, 0.0F};
  c.dt_s = dt;
  c.mode_ramp_s = 0.05F;
  c.fault_ramp_s = static_cast<float>(kFaultRampS);
  c.max_seq_gap = 5;
  c.autostart = Mode::kFull;
  controller::Supervisor<float> s(c);
  const auto timeout_ticks = static_cast<int64_t>(std::lround(kHeartbeatTimeoutS * kRateHz));
  const auto ramp_ticks = static_cast<int64_t>(std::lround(kFaultRampS * kRateHz));
  HeartbeatWatchdog w(timeout_ticks);
  constexpr int64_t kLastHeartbeat = 5000;  // the host dies after 1 s
  int64_t fault_tick = -1, zero_tick = -1;
  float previous = 0.0F;
  for (int64_t tick = 0; tick < 8000; ++tick) {
    if (tick % kHeartbeatEveryTicks == 0 && tick <= kLastHeartbeat) w.heard(tick);
    if (w.expired(tick)) {
      EXPECT_EQ(s.host_lost(), Reason::kHostLost);
      fault_tick = tick;
    }
    const auto out = s.step(healthy());
    if (tick == kLastHeartbeat) {
      ASSERT_EQ(out.mode, Mode::kFull);
      ASSERT_GT(std::fabs(out.command.f_r), 10.0F);  // a real force to take away
    }
    if (fault_tick >= 0) {
      EXPECT_EQ(out.mode, Mode::kFault);
      EXPECT_LE(std::fabs(out.command.f_r), std::fabs(previous) + 1e-6F) << tick;  // never grows
      if (zero_tick < 0 && out.command.f_r == 0.0F) zero_tick = tick;
      if (zero_tick >= 0) {
        EXPECT_EQ(out.command.f_r, 0.0F) << tick;
      }
    }
    previous = out.command.f_r;
  }
  EXPECT_EQ(fault_tick, kLastHeartbeat + timeout_ticks);
  ASSERT_GE(zero_tick, 0);
  EXPECT_LE(zero_tick - kLastHeartbeat, timeout_ticks + ramp_ticks);
  EXPECT_NE(s.faults() & controller::fault::kHostLost, 0U);
  EXPECT_EQ(s.host_lost(), Reason::kNone);  // reported once
  EXPECT_EQ(w.misses(), 1U);
}

TEST(Heartbeat, ALostHostBeforeArmingChangesNothing) {
  controller::SupervisorConfig<float> c{};
  c.dt_s = 2e-4F;
  c.mode_ramp_s = 0.05F;
  c.fault_ramp_s = 0.02F;
  controller::Supervisor<float> s(c);
  EXPECT_EQ(s.host_lost(), Reason::kNone);
  EXPECT_EQ(s.mode(), Mode::kDisabled);
}

}  // namespace
}  // namespace lucid::board
