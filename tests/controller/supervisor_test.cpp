// SPDX-License-Identifier: MIT
// The supervisor state machine, transition by transition: refusals with their reasons,
// bumpless ramps (bounded force step per tick), latched faults, bounded ramps to zero,
// degraded mode, once-only transition reports and autostart.
#include "lucid/controller/supervisor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace lucid::controller {
namespace {

constexpr double kDt = 2e-4;
constexpr double kRamp = 0.05;
constexpr double kFaultRamp = 0.02;
constexpr int64_t kSession = 7;
constexpr uint32_t kAllStable = mode_bit(Mode::kFF) | mode_bit(Mode::kFFAcc) | mode_bit(Mode::kFull);

SupervisorConfig<double> config(Mode autostart = Mode::kDisabled) {
  return {Gains<double>{16.0, 0.0, 300.0, 1.0, 0.08},
          kAllStable,
          Limits<double>{250.0, 0.0},
          kDt,
          kRamp,
          kFaultRamp,
          0.001,
          2,
          OnEstimateLoss::kDegrade,
          true,
          autostart};
}

// Constant inputs: FF = 16 * 1 = 16 N, acc = 300 * 0.1 = 30 N, force = -1 * 5 = -5 N.
TickInput<double> healthy() {
  TickInput<double> in{};
  in.estimate_inputs = {1.0, 1.0, 0.2, 0.1, 5.0, 0.0, 0.0, 0.0};
  in.sensor_inputs = {2.0, 2.0, 0.4, 0.2, 0.0, 0.0, 0.0, 0.0};  // differs, so its use is visible
  in.sensor_signals_fitted = true;
  in.sample_age_s = 1e-4;
  in.seq_gap = 0;
  in.estimate = EstimateHealth::kOk;
  return in;
}

RequestIn<double> req(RequestKind kind, Mode mode = Mode::kDisabled, int64_t session = kSession) {
  return {kind, session, mode, Gains<double>{16.0, 0.0, 300.0, 1.0, 0.08}, kAllStable, 0.0};
}

TickOutput<double> run_ticks(Supervisor<double>& s, const TickInput<double>& in, int n) {
  TickOutput<double> out{};
  for (int k = 0; k < n; ++k) out = s.step(in);
  return out;
}

constexpr int kRampTicks = static_cast<int>(kRamp / kDt);

TEST(Supervisor, StartsDisabledAtZeroForceAndArmsOnlyWithAFreshSample) {
  Supervisor<double> s(config());
  EXPECT_EQ(s.mode(), Mode::kDisabled);
  const auto refused = s.request(req(RequestKind::kArm));
  EXPECT_FALSE(refused.accepted);
  EXPECT_EQ(refused.refusal, Refusal::kNoSample);
  EXPECT_EQ(s.step(healthy()).command.f_r, 0.0);
  EXPECT_TRUE(s.request(req(RequestKind::kArm)).accepted);
  EXPECT_EQ(s.mode(), Mode::kArmed);
  EXPECT_EQ(run_ticks(s, healthy(), 100).command.f_r, 0.0);  // armed: still zero force
}

TEST(Supervisor, BadInputsWhileDisabledDoNotLatchAFaultButBlockArming) {
  Supervisor<double> s(config());
  auto stale = healthy();
  stale.sample_age_s = 0.5;
  const auto out = s.step(stale);
  EXPECT_EQ(out.mode, Mode::kDisabled);
  EXPECT_EQ(out.command.f_r, 0.0);
  EXPECT_EQ(s.request(req(RequestKind::kArm)).refusal, Refusal::kSampleStale);
  auto nan = healthy();
  nan.estimate_inputs.f_i = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(s.step(nan).command.f_r, 0.0);
  EXPECT_EQ(s.mode(), Mode::kDisabled);
  EXPECT_EQ(s.request(req(RequestKind::kArm)).refusal, Refusal::kSampleStale);
  (void)s.step(healthy());
  EXPECT_TRUE(s.request(req(RequestKind::kArm)).accepted);
  // Armed (zero force, but engaged): a stale sample now latches a fault.
  EXPECT_EQ(s.step(stale).mode, Mode::kFault);
}

TEST(Supervisor, RefusesWithTheReason) {
  Supervisor<double> s(config());
  (void)s.step(healthy());
  EXPECT_EQ(s.request(req(RequestKind::kRun, Mode::kFull)).refusal, Refusal::kNotArmed);
  EXPECT_EQ(s.request(req(RequestKind::kArm, Mode::kDisabled, 0)).refusal, Refusal::kBadValue);
  EXPECT_EQ(s.request(req(RequestKind::kResetFault)).refusal, Refusal::kNotFaulted);
  auto diverged_first = healthy();
  diverged_first.estimate = EstimateHealth::kDiverged;
  (void)s.step(diverged_first);
  EXPECT_EQ(s.request(req(RequestKind::kArm)).refusal, Refusal::kEstimateUnhealthy);
  (void)s.step(healthy());
  ASSERT_TRUE(s.request(req(RequestKind::kArm)).accepted);
  EXPECT_EQ(s.request(req(RequestKind::kArm)).refusal, Refusal::kAlreadyArmed);
  EXPECT_EQ(s.request(req(RequestKind::kRun, Mode::kArmed)).refusal, Refusal::kBadMode);
  EXPECT_EQ(s.request(req(RequestKind::kRun, Mode::kFull, kSession + 1)).refusal, Refusal::kSessionBusy);
  auto bad = req(RequestKind::kSetForceTarget);
  bad.f_des_n = 300.0;  // beyond the 250 N limit
  EXPECT_EQ(s.request(bad).refusal, Refusal::kBadValue);
  // Stale inputs: the estimate is needed by FULL but not by arming.
  auto stale = healthy();
  stale.estimate = EstimateHealth::kDiverged;
  (void)s.step(stale);
  EXPECT_EQ(s.request(req(RequestKind::kRun, Mode::kFull)).refusal, Refusal::kEstimateUnhealthy);
  // With signals from the estimate, FF needs it too.
  EXPECT_EQ(s.request(req(RequestKind::kRun, Mode::kFF)).refusal, Refusal::kEstimateUnhealthy);
  EXPECT_EQ(s.mode(), Mode::kArmed);
}

TEST(Supervisor, WithSensorSignalsFeedforwardRunsWithoutAnEstimator) {
  auto c = config();
  c.estimate_signals = false;
  Supervisor<double> s(c);
  auto none = healthy();
  none.estimate = EstimateHealth::kStale;  // no estimator at all
  (void)s.step(none);
  ASSERT_TRUE(s.request(req(RequestKind::kArm)).accepted);
  EXPECT_EQ(s.request(req(RequestKind::kRun, Mode::kFull)).refusal, Refusal::kEstimateUnhealthy);
  ASSERT_TRUE(s.request(req(RequestKind::kRun, Mode::kFFAcc)).accepted);
  const auto out = run_ticks(s, none, 2 * kRampTicks);
  EXPECT_EQ(out.mode, Mode::kFFAcc);
  EXPECT_FALSE(out.degraded);
  EXPECT_NEAR(out.command.f_r, 16.0 * 1.0 + 300.0 * 0.1, 1e-9);  // estimate_inputs carry the sensor signals here
}

TEST(Supervisor, RefusesToArmWithUnstableGains) {
  auto c = config();
  c.stable_modes = mode_bit(Mode::kFF) | mode_bit(Mode::kFull);  // FF_ACC unstable
  Supervisor<double> s(c);
  (void)s.step(healthy());
  EXPECT_EQ(s.request(req(RequestKind::kArm)).refusal, Refusal::kUnstableGains);
  auto gains = req(RequestKind::kSetGains);
  gains.stable_modes = mode_bit(Mode::kFFAcc);
  EXPECT_EQ(s.request(gains).refusal, Refusal::kUnstableGains);
  gains.stable_modes = kAllStable;
  gains.gains.kp_force = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(s.request(gains).refusal, Refusal::kBadValue);
  gains.gains.kp_force = 2.0;
  EXPECT_TRUE(s.request(gains).accepted);
  EXPECT_EQ(s.gains().kp_force, 2.0);
  EXPECT_TRUE(s.request(req(RequestKind::kArm)).accepted);
  EXPECT_TRUE(s.request(req(RequestKind::kRun, Mode::kFull)).accepted);
  EXPECT_EQ(s.request(gains).refusal, Refusal::kRunning);
  // A mode the gains were not verified in cannot run.
  auto partial = config();
  partial.stable_modes = mode_bit(Mode::kFFAcc) | mode_bit(Mode::kFull);
  Supervisor<double> p(partial);
  (void)p.step(healthy());
  ASSERT_TRUE(p.request(req(RequestKind::kArm)).accepted);
  EXPECT_EQ(p.request(req(RequestKind::kRun, Mode::kFF)).refusal, Refusal::kUnstableGains);
  EXPECT_TRUE(p.request(req(RequestKind::kRun, Mode::kFull)).accepted);
}

TEST(Supervisor, RunningRampsTheForceInWithoutAStep) {
  Supervisor<double> s(config());
  (void)s.step(healthy());
  ASSERT_TRUE(s.request(req(RequestKind::kArm)).accepted);
  ASSERT_TRUE(s.request(req(RequestKind::kRun, Mode::kFull)).accepted);
  const double target = 16.0 + 30.0 - 5.0;
  double previous = 0.0;
  double max_step = 0.0;
  for (int k = 0; k < 2 * kRampTicks; ++k) {
    const auto out = s.step(healthy());
    max_step = std::max(max_step, std::fabs(out.command.f_r - previous));
    previous = out.command.f_r;
  }
  EXPECT_NEAR(previous, target, 1e-9);
  EXPECT_LE(max_step, std::fabs(target) / kRampTicks * 1.0001);  // linear fade over mode_ramp_s
  EXPECT_FALSE(s.step(healthy()).ramping);
}

TEST(Supervisor, ModeChangesAndDisarmAreBumpless) {
  Supervisor<double> s(config());
  (void)s.step(healthy());
  ASSERT_TRUE(s.request(req(RequestKind::kArm)).accepted);
  ASSERT_TRUE(s.request(req(RequestKind::kRun, Mode::kFull)).accepted);
  (void)run_ticks(s, healthy(), 2 * kRampTicks);
  ASSERT_TRUE(s.request(req(RequestKind::kRun, Mode::kFF)).accepted);
  double previous = s.step(healthy()).command.f_r;
  double max_step = 0.0;
  for (int k = 0; k < 2 * kRampTicks; ++k) {
    const double f = s.step(healthy()).command.f_r;
    max_step = std::max(max_step, std::fabs(f - previous));
    previous = f;
  }
  EXPECT_NEAR(previous, 16.0, 1e-9);  // FF only
  EXPECT_LE(max_step, 25.0 / kRampTicks * 1.0001);
  ASSERT_TRUE(s.request(req(RequestKind::kDisarm)).accepted);
  EXPECT_EQ(s.owner_session(), 0);
  const auto first = s.step(healthy());
  EXPECT_EQ(first.mode, Mode::kDisabled);
  EXPECT_GT(first.command.f_r, 15.0);  // fading, not dropped
  EXPECT_TRUE(first.ramping);
  EXPECT_EQ(run_ticks(s, healthy(), kRampTicks).command.f_r, 0.0);
}

TEST(Supervisor, NonFiniteInputGivesZeroForceAtOnceAndLatches) {
  Supervisor<double> s(config(Mode::kFull));
  (void)run_ticks(s, healthy(), 2 * kRampTicks);
  ASSERT_EQ(s.mode(), Mode::kFull);
  auto nan = healthy();
  nan.sensor_inputs.xdd_h = std::numeric_limits<double>::quiet_NaN();
  const auto out = s.step(nan);
  EXPECT_EQ(out.mode, Mode::kFault);
  EXPECT_EQ(out.transition, Reason::kNanInput);
  EXPECT_EQ(out.command.f_r, 0.0);
  EXPECT_TRUE(out.command.flags & flag::kSafeStop);
  EXPECT_TRUE(s.faults() & fault::kNanInput);
  // Latched: healthy inputs do not clear it, arming is refused, reset works, autostart is spent.
  EXPECT_EQ(run_ticks(s, healthy(), 100).mode, Mode::kFault);
  EXPECT_EQ(s.request(req(RequestKind::kArm)).refusal, Refusal::kFaultLatched);
  EXPECT_EQ(s.request(req(RequestKind::kRun, Mode::kFull)).refusal, Refusal::kFaultLatched);
  EXPECT_TRUE(s.request(req(RequestKind::kResetFault, Mode::kDisabled, 99)).accepted);  // any session may reset
  EXPECT_EQ(s.faults(), 0U);
  EXPECT_EQ(run_ticks(s, healthy(), 100).mode, Mode::kDisabled);
  EXPECT_TRUE(s.request(req(RequestKind::kArm)).accepted);
}

double ticks_to_zero(Supervisor<double>& s, const TickInput<double>& bad, double* first_f) {
  *first_f = s.step(bad).command.f_r;
  for (int k = 1; k < 100000; ++k) {
    if (s.step(bad).command.f_r == 0.0) return (k + 1) * kDt;
  }
  return 1e9;
}

TEST(Supervisor, StaleSampleFaultsAndRampsToZeroWithinTheBound) {
  Supervisor<double> s(config(Mode::kFull));
  (void)run_ticks(s, healthy(), 2 * kRampTicks);
  auto stale = healthy();
  stale.sample_age_s = 0.0011;
  double first = 0.0;
  const double t_zero = ticks_to_zero(s, stale, &first);
  EXPECT_GT(first, 30.0);  // a ramp, not a step
  EXPECT_LE(t_zero, kFaultRamp + 1e-9);
  EXPECT_TRUE(s.faults() & fault::kSampleStale);
}

TEST(Supervisor, SequenceGapBeyondTheLimitFaults) {
  Supervisor<double> s(config(Mode::kFull));
  (void)run_ticks(s, healthy(), 10);
  auto gap = healthy();
  gap.seq_gap = 2;  // at the limit: fine
  EXPECT_EQ(s.step(gap).mode, Mode::kFull);
  gap.seq_gap = 3;
  const auto out = s.step(gap);
  EXPECT_EQ(out.mode, Mode::kFault);
  EXPECT_EQ(out.transition, Reason::kSeqGap);
}

TEST(Supervisor, LostEstimateDegradesToFeedforwardAndAccelerationOnTheSensors) {
  Supervisor<double> s(config(Mode::kFull));
  (void)run_ticks(s, healthy(), 2 * kRampTicks);
  auto lost = healthy();
  lost.estimate = EstimateHealth::kStale;
  const auto out = s.step(lost);
  EXPECT_EQ(out.mode, Mode::kFFAcc);
  EXPECT_TRUE(out.degraded);
  EXPECT_EQ(out.transition, Reason::kEstimateStale);
  EXPECT_TRUE(out.command.flags & flag::kDegraded);
  EXPECT_EQ(s.step(lost).transition, Reason::kNone);  // reported once
  // After the fade: FF + acc on the raw sensors (16 * 2 + 300 * 0.2), no force feedback.
  const auto later = run_ticks(s, lost, 2 * kRampTicks);
  EXPECT_NEAR(later.command.f_r, 32.0 + 60.0, 1e-9);
  EXPECT_EQ(later.mode, Mode::kFFAcc);
  // The estimate returns: still degraded until a request, which then ramps force feedback in.
  EXPECT_TRUE(run_ticks(s, healthy(), 10).degraded);
  // Autostart owns no session: any session may request.
  EXPECT_TRUE(s.request(req(RequestKind::kRun, Mode::kFull)).accepted);
  const auto back = run_ticks(s, healthy(), 2 * kRampTicks);
  EXPECT_FALSE(back.degraded);
  EXPECT_NEAR(back.command.f_r, 41.0, 1e-9);
}

TEST(Supervisor, LostEstimateStopsWhenConfigured) {
  auto c = config(Mode::kFull);
  c.on_estimate_loss = OnEstimateLoss::kStop;
  Supervisor<double> s(c);
  (void)run_ticks(s, healthy(), 2 * kRampTicks);
  auto diverged = healthy();
  diverged.estimate = EstimateHealth::kDiverged;
  double first = 0.0;
  EXPECT_LE(ticks_to_zero(s, diverged, &first), kFaultRamp + 1e-9);
  EXPECT_EQ(s.mode(), Mode::kFault);
  EXPECT_TRUE(s.faults() & fault::kEstimate);
}

TEST(Supervisor, WithoutHumanSensorsALostEstimateStops) {
  Supervisor<double> s(config(Mode::kFull));
  auto in = healthy();
  in.sensor_signals_fitted = false;
  (void)run_ticks(s, in, 10);
  in.estimate = EstimateHealth::kStale;
  EXPECT_EQ(s.step(in).mode, Mode::kFault);
}

TEST(Supervisor, AutostartWaitsForAHealthyEstimateAndRunsOnce) {
  Supervisor<double> s(config(Mode::kFull));
  auto init = healthy();
  init.estimate = EstimateHealth::kDiverged;  // not initialised yet
  EXPECT_EQ(run_ticks(s, init, 10).mode, Mode::kDisabled);
  const auto out = s.step(healthy());
  EXPECT_EQ(out.mode, Mode::kFull);
  EXPECT_EQ(out.transition, Reason::kAutostart);
  EXPECT_EQ(out.previous_mode, Mode::kDisabled);
  ASSERT_TRUE(s.request(req(RequestKind::kDisarm)).accepted);
  EXPECT_EQ(run_ticks(s, healthy(), 2 * kRampTicks).mode, Mode::kDisabled);  // not again
}

TEST(Supervisor, ForceTargetRampsAndEntersTheForceFeedback) {
  auto c = config(Mode::kFull);
  c.gains = Gains<double>{0.0, 0.0, 0.0, 1.0, 0.0};  // force feedback only
  Supervisor<double> s(c);
  auto in = healthy();
  in.estimate_inputs.f_i = 0.0;
  (void)run_ticks(s, in, 2 * kRampTicks);
  auto target = req(RequestKind::kSetForceTarget);
  target.f_des_n = 10.0;
  ASSERT_TRUE(s.request(target).accepted);
  EXPECT_LT(s.step(in).command.f_r, 10.0);  // ramped
  EXPECT_NEAR(run_ticks(s, in, kRampTicks).command.f_r, 10.0, 1e-9);
  EXPECT_EQ(s.force_target_n(), 10.0);
}

}  // namespace
}  // namespace lucid::controller

namespace lucid::controller {
namespace {

// Issue "Fail-safe defects", point 4: SIGSTOP of the controller zeroed the drive (its watchdog),
// and on resume the command stepped 0 -> -16.6 N, later -149.6 N, silently back in FULL.
TEST(Supervisor, AfterTheDrivesWatchdogZeroEveryTermReentersThroughARampAsLongAsTheZero) {
  // A long zero (a 0.2 s stall: 1000 samples say so) re-enters over the whole mode ramp.
  Supervisor<double> s(config(Mode::kFull));
  (void)run_ticks(s, healthy(), 3 * kRampTicks);
  ASSERT_NEAR(s.step(healthy()).command.f_r, 41.0, 1e-9);  // pushing with 41 N
  auto zeroed = healthy();
  zeroed.drive_timeout = true;  // the drive applied 0 N for want of a command
  double previous = 0.0;
  for (int k = 0; k < 1000; ++k) {
    const auto out = s.step(zeroed);
    EXPECT_EQ(out.mode, Mode::kFull);
    EXPECT_LE(std::fabs(out.command.f_r), 41.0 / kRampTicks * 1.0001) << k;  // stays near zero
    previous = out.command.f_r;
  }
  double max_step = 0.0;
  for (int k = 0; k < 2 * kRampTicks; ++k) {
    const double f = s.step(healthy()).command.f_r;
    max_step = std::max(max_step, std::fabs(f - previous));
    previous = f;
  }
  EXPECT_LE(max_step, 41.0 / kRampTicks * 1.0001);
  EXPECT_NEAR(previous, 41.0, 1e-9);
  EXPECT_EQ(s.drive_restarts(), 1000);
}

TEST(Supervisor, AfterAShortDriveZeroTheWayBackTakesAsLongAsTheZeroAtLeastTwoMilliseconds) {
  Supervisor<double> s(config(Mode::kFull));
  (void)run_ticks(s, healthy(), 3 * kRampTicks);
  auto zeroed = healthy();
  zeroed.drive_timeout = true;
  double previous = s.step(zeroed).command.f_r;  // one sample: a blip
  constexpr int kMinTicks = 10;                  // kReentryMinS at 5 kHz
  double max_step = 0.0;
  int back_at = -1;
  for (int k = 0; k < 3 * kMinTicks; ++k) {
    const double f = s.step(healthy()).command.f_r;
    max_step = std::max(max_step, std::fabs(f - previous));
    if (back_at < 0 && std::fabs(f - 41.0) < 1e-9) back_at = k;
    previous = f;
  }
  EXPECT_LE(max_step, 41.0 / kMinTicks * 1.0001);  // a ramp, not a step
  EXPECT_GE(back_at, kMinTicks - 2);
  EXPECT_LE(back_at, kMinTicks);
  // Then requests fade at the normal rate again.
  ASSERT_TRUE(s.request(req(RequestKind::kRun, Mode::kFF)).accepted);
  const double before = s.step(healthy()).command.f_r;
  EXPECT_LE(std::fabs(s.step(healthy()).command.f_r - before), 25.0 / kRampTicks * 1.0001);
}

// Issue 16's fault matrix: a late command 9 ticks into the way back from a 0.3 s stall gave a
// 25-tick zero, and the next way back took 25 ticks: 177 N back within 5 ms.
TEST(Supervisor, AShortZeroThatCutsALongWayBackShortDoesNotMakeTheNextOneFaster) {
  Supervisor<double> s(config(Mode::kFull));
  (void)run_ticks(s, healthy(), 3 * kRampTicks);
  auto zeroed = healthy();
  zeroed.drive_timeout = true;
  (void)run_ticks(s, zeroed, 1500);                        // 0.3 s stall: the way back takes the whole ramp
  (void)run_ticks(s, healthy(), 9);                        // 9 ticks into it
  double previous = run_ticks(s, zeroed, 25).command.f_r;  // a 25-tick zero cuts it short
  double max_step = 0.0;
  int back_at = -1;
  for (int k = 0; k < 2 * kRampTicks; ++k) {
    const double f = s.step(healthy()).command.f_r;
    max_step = std::max(max_step, std::fabs(f - previous));
    if (back_at < 0 && std::fabs(f - 41.0) < 1e-9) back_at = k;
    previous = f;
  }
  EXPECT_LE(max_step, 41.0 / kRampTicks * 1.0001);  // the whole ramp's step, not 1/25 of the force
  EXPECT_GE(back_at, kRampTicks - 2);
}

TEST(Supervisor, ShortZerosAfterTheCutWayBackWouldHaveEndedGetTheirOwnShortRampsAgain) {
  Supervisor<double> s(config(Mode::kFull));
  (void)run_ticks(s, healthy(), 3 * kRampTicks);
  auto zeroed = healthy();
  zeroed.drive_timeout = true;
  (void)run_ticks(s, zeroed, 1500);
  (void)run_ticks(s, healthy(), 9);
  (void)run_ticks(s, zeroed, 25);
  (void)run_ticks(s, healthy(), 2 * kRampTicks);  // back in, past where the cut way back would end
  double previous = s.step(zeroed).command.f_r;   // a one-sample blip
  constexpr int kMinTicks = 10;                   // kReentryMinS at 5 kHz
  int back_at = -1;
  for (int k = 0; k < 3 * kMinTicks && back_at < 0; ++k) {
    const double f = s.step(healthy()).command.f_r;
    if (std::fabs(f - 41.0) < 1e-9) back_at = k;
    previous = f;
  }
  EXPECT_GE(back_at, kMinTicks - 2);
  EXPECT_LE(back_at, kMinTicks);
  EXPECT_NEAR(previous, 41.0, 1e-9);
}

TEST(Supervisor, AFaultAfterTheDrivesWatchdogZeroStartsItsRampAtZero) {
  Supervisor<double> s(config(Mode::kFull));
  (void)run_ticks(s, healthy(), 3 * kRampTicks);
  auto zeroed_and_stale = healthy();
  zeroed_and_stale.drive_timeout = true;
  zeroed_and_stale.sample_age_s = 0.5;
  const auto out = s.step(zeroed_and_stale);
  EXPECT_EQ(out.mode, Mode::kFault);
  EXPECT_EQ(out.command.f_r, 0.0);  // the drive is at zero: nothing to ramp down from
}

// Point 5: a dead plant left the controller reporting FULL.
TEST(Supervisor, ALostSampleStreamFaultsWhenEngagedAndNotWhenDisabled) {
  Supervisor<double> idle(config());
  (void)idle.step(healthy());
  EXPECT_EQ(idle.sample_lost(), Reason::kNone);
  EXPECT_EQ(idle.mode(), Mode::kDisabled);

  Supervisor<double> s(config(Mode::kFull));
  (void)run_ticks(s, healthy(), 10);
  ASSERT_EQ(s.mode(), Mode::kFull);
  EXPECT_EQ(s.sample_lost(), Reason::kSampleLost);
  EXPECT_EQ(s.mode(), Mode::kFault);
  EXPECT_TRUE(s.faults() & fault::kSampleLost);
  EXPECT_EQ(s.sample_lost(), Reason::kNone);  // reported once
  const auto next = s.step(healthy());        // the source comes back: still latched, zero force
  EXPECT_EQ(next.mode, Mode::kFault);
  EXPECT_EQ(next.command.f_r, 0.0);
  EXPECT_EQ(next.transition, Reason::kNone);  // already reported by sample_lost()
  EXPECT_EQ(s.request(req(RequestKind::kArm)).refusal, Refusal::kFaultLatched);
}

// Point 6: a second publisher is a fault when engaged and blocks arming otherwise.
TEST(Supervisor, AStreamConflictGivesZeroForceAtOnceAndBlocksArming) {
  Supervisor<double> s(config(Mode::kFull));
  (void)run_ticks(s, healthy(), 3 * kRampTicks);
  auto conflict = healthy();
  conflict.stream_conflict = true;
  const auto out = s.step(conflict);
  EXPECT_EQ(out.mode, Mode::kFault);
  EXPECT_EQ(out.command.f_r, 0.0);  // whose was the last command? zero at once
  EXPECT_EQ(out.transition, Reason::kStreamConflict);
  EXPECT_TRUE(s.faults() & fault::kStreamConflict);
  ASSERT_TRUE(s.request(req(RequestKind::kResetFault)).accepted);
  (void)s.step(conflict);
  EXPECT_EQ(s.request(req(RequestKind::kArm)).refusal, Refusal::kStreamConflict);
  (void)s.step(healthy());
  EXPECT_TRUE(s.request(req(RequestKind::kArm)).accepted);
}

// Point 7: absurd but finite values.
TEST(Supervisor, AnAbsurdSampleGivesZeroForceAtOnceLikeANaN) {
  Supervisor<double> s(config(Mode::kFull));
  (void)run_ticks(s, healthy(), 3 * kRampTicks);
  auto absurd = healthy();
  absurd.sample_plausible = false;
  const auto out = s.step(absurd);
  EXPECT_EQ(out.mode, Mode::kFault);
  EXPECT_EQ(out.command.f_r, 0.0);
  EXPECT_EQ(out.transition, Reason::kNanInput);
}

TEST(Supervisor, AnImplausibleEstimateDegradesWithItsOwnReason) {
  Supervisor<double> s(config(Mode::kFull));
  (void)run_ticks(s, healthy(), 3 * kRampTicks);
  auto implausible = healthy();
  implausible.estimate = EstimateHealth::kImplausible;
  const auto out = s.step(implausible);
  EXPECT_TRUE(out.degraded);
  EXPECT_EQ(out.transition, Reason::kEstimateImplausible);
  (void)s.request(req(RequestKind::kDisarm));
  (void)run_ticks(s, implausible, 2 * kRampTicks);
  EXPECT_EQ(s.request(req(RequestKind::kArm)).refusal, Refusal::kEstimateUnhealthy);
}

// Point 3: with recover_ticks the degraded state ends by itself, bumplessly.
TEST(Supervisor, WithRecoverTicksTheForceFeedbackFadesBackInAfterAHealthyStretch) {
  auto c = config(Mode::kFull);
  c.recover_ticks = 50;
  Supervisor<double> s(c);
  (void)run_ticks(s, healthy(), 3 * kRampTicks);
  auto lost = healthy();
  lost.estimate = EstimateHealth::kStale;
  ASSERT_TRUE(s.step(lost).degraded);
  (void)run_ticks(s, lost, 2 * kRampTicks);
  EXPECT_TRUE(run_ticks(s, healthy(), 49).degraded);
  (void)s.step(lost);  // a bad one restarts the count
  EXPECT_TRUE(run_ticks(s, healthy(), 48).degraded);
  double previous = s.step(healthy()).command.f_r;  // the 49th healthy one, still degraded
  const auto back = s.step(healthy());
  EXPECT_FALSE(back.degraded);
  EXPECT_EQ(back.mode, Mode::kFull);
  EXPECT_EQ(back.transition, Reason::kRecovered);
  EXPECT_EQ(s.recoveries(), 1);
  double max_step = std::fabs(back.command.f_r - previous);  // the recovery tick itself too
  previous = back.command.f_r;
  for (int k = 0; k < 2 * kRampTicks; ++k) {
    const double f = s.step(healthy()).command.f_r;
    max_step = std::max(max_step, std::fabs(f - previous));
    previous = f;
  }
  EXPECT_NEAR(previous, 41.0, 1e-9);
  // FF+acc on the sensors (92 N) back to 41 N on the estimate, force feedback (-5 N) fading in: a ramp.
  EXPECT_LE(max_step, (51.0 + 5.0) / kRampTicks * 1.0001);
}

}  // namespace
}  // namespace lucid::controller
