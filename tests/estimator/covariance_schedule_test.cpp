// SPDX-License-Identifier: MIT
// The covariance schedule: where a tick is in the sensor pattern, when a position's posterior
// covariance counts as converged, the known-covariance update against the filter's own update,
// and the bench estimator with and without it on simulated data with dropouts, rejected and
// lost samples, outliers and a restart.
#include "lucid/estimator/covariance_schedule.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "lucid/estimator/bench_config.hpp"
#include "lucid/estimator/bench_estimator.hpp"
#include "lucid/estimator/bench_setup.hpp"
#include "lucid/estimator/kalman_filter.hpp"
#include "lucid/plant_sim/sim_setup.hpp"

namespace lucid::estimator {
namespace {

constexpr uint32_t kLean = 0b0011011U;  // encoders: x_r, xd_r, x_h, xd_h
constexpr uint32_t kRich = 0b0111111U;  // and the IMUs

using Schedule = CovarianceSchedule<double, 2, 8>;

TEST(CovarianceSchedule, AKeyIsTheMaskThePositionInItsRunAndTheTwoRunsBefore) {
  Schedule s;
  s.restart();
  for (int i = 0; i < 12; ++i) s.advance(kLean);
  s.advance(kRich);
  // The first encoder tick after an IMU tick that closed a run of 12.
  ScheduleKey k = s.key(kLean);
  EXPECT_EQ(k.mask, kLean);
  EXPECT_EQ(k.position, 0);
  EXPECT_EQ(k.mask1, kRich);
  EXPECT_EQ(k.length1, 1);
  EXPECT_EQ(k.mask2, kLean);
  EXPECT_EQ(k.length2, 12);
  for (int i = 0; i < 13; ++i) s.advance(kLean);
  // Thirteen ticks in: the same run.
  k = s.key(kLean);
  EXPECT_EQ(k.position, 13);
  EXPECT_EQ(k.mask1, kRich);
  EXPECT_EQ(k.length2, 12);
  // The IMU tick after 13 encoder ticks differs from the one after 12.
  const ScheduleKey after13 = s.key(kRich);
  EXPECT_EQ(after13.position, 0);
  EXPECT_EQ(after13.mask1, kLean);
  EXPECT_EQ(after13.length1, 13);
  EXPECT_EQ(after13.mask2, kRich);
  EXPECT_EQ(after13.length2, 1);
  // A long run is clamped: its positions share one key.
  for (int i = 0; i < 100; ++i) s.advance(kLean);
  EXPECT_EQ(s.key(kLean).position, Schedule::kMaxRun);
  s.advance(kLean);
  EXPECT_EQ(s.key(kLean), s.key(kLean));
  EXPECT_EQ(s.key(kRich).length1, Schedule::kMaxRun);
  // Right after a restart the history is the restart mask: nothing learned before matches.
  s.restart();
  EXPECT_EQ(s.key(kLean).mask1, Schedule::kRestartMask);
}

/// Learns `p` at `k` until it is confirmed and the schedule has settled.
template <class S>
void confirm_and_settle(S& s, const ScheduleKey& k, const Schedule::Covariance& p) {
  for (int i = 0; i <= Schedule::kConfirmations + Schedule::kSettleTicks; ++i) s.learn(k, p);
}

TEST(CovarianceSchedule, APositionIsUsedOnlyAfterTheSameCovarianceAtEveryOneOfItsConfirmations) {
  Schedule s;
  s.restart();
  const ScheduleKey k = s.key(kLean);
  Schedule::Covariance p;
  p << 4.0, 1.0, 1.0, 9.0;
  s.learn(k, p);  // first seen
  // Within the tolerance: |ΔP_ij| <= 1e-4 sqrt(P_ii P_jj).
  Schedule::Covariance q = p;
  q(0, 1) += 0.5e-4 * std::sqrt(4.0 * 9.0);
  for (int i = 0; i < Schedule::kConfirmations + Schedule::kSettleTicks; ++i) {
    EXPECT_EQ(s.confirmed(k), nullptr) << i;  // confirming, then settling
    s.learn(k, q);
  }
  ASSERT_NE(s.confirmed(k), nullptr);
  EXPECT_DOUBLE_EQ((*s.confirmed(k))(1, 1), 9.0);  // the first one stays
  // A covariance beyond the tolerance replaces the entry and starts its confirmations again.
  Schedule::Covariance far = p;
  far(1, 1) += 2e-4 * 9.0;
  s.learn(k, far);
  EXPECT_EQ(s.confirmed(k), nullptr);
  confirm_and_settle(s, k, far);
  ASSERT_NE(s.confirmed(k), nullptr);
  // NaN never matches.
  Schedule::Covariance nan = far;
  nan(0, 0) = std::numeric_limits<double>::quiet_NaN();
  s.learn(k, nan);
  EXPECT_EQ(s.confirmed(k), nullptr);
  // A restart forgets every confirmation.
  confirm_and_settle(s, k, far);
  ASSERT_NE(s.confirmed(k), nullptr);
  s.restart();
  EXPECT_EQ(s.confirmed(k), nullptr);
}

TEST(CovarianceSchedule, LeavingTheScheduleHoldsEveryPositionBackUntilItHasSettledAgain) {
  Schedule s;
  s.restart();
  const ScheduleKey a = s.key(kLean);
  ScheduleKey b = a;
  b.position = 3;
  const Schedule::Covariance p = Schedule::Covariance::Identity();
  confirm_and_settle(s, a, p);
  confirm_and_settle(s, b, p);
  ASSERT_NE(s.confirmed(a), nullptr);
  // A position not seen before (the schedule was left): a's P⁺ is held back, though a is
  // still confirmed, until kSettleTicks computed ticks have matched their positions.
  ScheduleKey off = a;
  off.mask1 = 0;
  s.learn(off, p);
  EXPECT_EQ(s.confirmed(a), nullptr);
  for (int i = 0; i < Schedule::kSettleTicks - 1; ++i) s.learn(i % 2 == 0 ? a : b, p);
  EXPECT_EQ(s.confirmed(a), nullptr);
  s.learn(b, p);
  EXPECT_NE(s.confirmed(a), nullptr);
  EXPECT_NE(s.confirmed(b), nullptr);
}

TEST(CovarianceSchedule, APositionAsFarIntoARunAsTheClampIsNeverLearned) {
  Schedule s;
  s.restart();
  for (int i = 0; i < Schedule::kMaxRun; ++i) s.advance(kLean);
  const ScheduleKey k = s.key(kLean);
  ASSERT_EQ(k.position, Schedule::kMaxRun);
  confirm_and_settle(s, k, Schedule::Covariance::Identity());
  EXPECT_EQ(s.size(), 0);
  EXPECT_EQ(s.confirmed(k), nullptr);
}

TEST(CovarianceSchedule, AFullScheduleReplacesOnlyUnconfirmedPositions) {
  CovarianceSchedule<double, 2, 2> s;
  s.restart();
  const Schedule::Covariance p = Schedule::Covariance::Identity();
  ScheduleKey a = s.key(kLean), b = s.key(kRich), c = a;
  c.position = 7;
  confirm_and_settle(s, a, p);
  s.learn(b, p);
  s.learn(c, p);  // takes b's slot: b was not confirmed
  EXPECT_EQ(s.size(), 2);
  confirm_and_settle(s, c, p);
  EXPECT_NE(s.confirmed(c), nullptr);
  s.learn(b, p);  // both confirmed: b is not learned, and that is counted
  EXPECT_EQ(s.not_learned(), 1);
  confirm_and_settle(s, a, p);
  EXPECT_NE(s.confirmed(a), nullptr);
}

// The known-covariance update against the filter's own row-wise update, on a random model.
TEST(KalmanFilter, TheUpdateWithAKnownPosteriorIsTheFiltersOwnUpdate) {
  constexpr int kNx = 5, kNz = 4;
  using Filter = KalmanFilter<double, kNx, 1, kNz>;
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  Filter::Model m;
  for (int i = 0; i < kNx; ++i) {
    for (int j = 0; j < kNx; ++j) m.a(i, j) = (i == j ? 1.0 : 0.0) + 0.05 * g(rng);
    for (int j = 0; j < kNz; ++j) m.c(j, i) = g(rng);
  }
  Eigen::Matrix<double, kNx, kNx> l = Eigen::Matrix<double, kNx, kNx>::Zero();
  for (int i = 0; i < kNx; ++i) {
    for (int j = 0; j <= i; ++j) l(i, j) = 0.3 * g(rng);
  }
  m.q = l * l.transpose() + 0.01 * Eigen::Matrix<double, kNx, kNx>::Identity();
  m.r = Eigen::Vector4d(0.5, 2.0, 0.01, 7.0).asDiagonal();
  m.rows = index_rows(m.r);
  for (const uint32_t mask : {0b1111U, 0b0101U, 0b1000U, 0U}) {
    Filter full, known;
    Filter::State x0;
    for (int i = 0; i < kNx; ++i) x0(i) = g(rng);
    full.reset(x0, 3.0 * Filter::Covariance::Identity());
    for (int t = 0; t < 5; ++t) {
      Filter::Measurement nu;
      for (int j = 0; j < kNz; ++j) nu(j) = g(rng);
      Filter::Input u;
      u(0) = g(rng);
      known.reset(full.state(), full.covariance());
      full.predict(m, u);
      const auto a = full.update_innovation(nu, m.c, m.r, m.rows, mask);
      known.predict_state(m, u);
      const auto b = known.update_known_posterior(nu, m.c, m.r, mask, full.covariance());
      EXPECT_EQ(a.status, b.status) << mask;
      EXPECT_EQ(a.dof, b.dof);
      EXPECT_NEAR(a.nis, b.nis, 1e-9 * (1.0 + a.nis)) << mask;
      EXPECT_LT((full.state() - known.state()).norm(), 1e-10 * (1.0 + full.state().norm())) << mask;
      EXPECT_EQ(full.covariance(), known.covariance());
    }
    // Gated: neither commits anything.
    if (mask != 0U) {
      Filter::Measurement nu = Filter::Measurement::Constant(100.0);
      known.reset(full.state(), full.covariance());
      const Filter::State before = known.state();
      const auto b = known.update_known_posterior(nu, m.c, m.r, mask, full.covariance(), 1.0);
      EXPECT_EQ(b.status, UpdateStatus::kGated);
      EXPECT_EQ(known.state(), before);
    }
  }
}

template <typename Scalar>
struct Comparison {
  double max_abs_diff_n = 0.0;
  double max_rel_var_diff = 0.0;
  int64_t reused = 0;
  int64_t reused_last_second = 0;
  int64_t ticks = 0;
  int64_t resets = 0;
  int64_t worst_tick = 0;
  double outlier_jump_n = 0.0;      ///< |Δf_i| of the computed estimate at the outlier
  double max_outlier_diff_n = 0.0;  ///< the largest difference in the 100 ticks from the outlier
};

constexpr int64_t kOutlierTick = 17500;
constexpr int64_t kOutlierTicks = 100;

// The same samples through the estimator computing its covariance and through one taking it
// from the schedule; the events are applied to both alike.
template <typename Scalar>
Comparison<Scalar> compare(double seconds) {
  SystemConfig c;
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  bench::Config<Scalar> cfg = bench::cast_config<Scalar>(bench_config(c));
  cfg.reuse_covariance = false;
  bench::Estimator<Scalar> computed(cfg);
  cfg.reuse_covariance = true;
  bench::Estimator<Scalar> scheduled(cfg);
  Comparison<Scalar> out;
  const auto ticks = static_cast<int64_t>(seconds * c.loop.rate_hz);
  const int64_t last_second = ticks - static_cast<int64_t>(c.loop.rate_hz);
  int64_t reused_at_last_second = 0;
  double previous_f_i = 0.0;
  for (int64_t k = 0; k < ticks; ++k) {
    const plant_sim::Measured m = sim.measure();
    bench::Sample<Scalar> s{Scalar(m.x_r),  Scalar(m.xd_r),  Scalar(m.xdd_r), Scalar(m.f_r), Scalar(m.x_h),
                            Scalar(m.xd_h), Scalar(m.xdd_h), Scalar(m.f_i),   m.valid,       m.fresh};
    int64_t elapsed = 1;
    const double t = static_cast<double>(k) / c.loop.rate_hz;
    if (k == 7500) elapsed = 100000;                                                // a restart (stale)
    if (t >= 2.0 && t < 2.05) s.fresh &= ~(sensor_bit::kXddR | sensor_bit::kXddH);  // the IMUs drop out
    if (k == 12345) s.x_h = std::numeric_limits<Scalar>::quiet_NaN();               // a rejected row
    if (k == 15000) elapsed = 3;                                                    // two samples lost
    if (k == kOutlierTick) s.x_r += Scalar(0.05);                                   // an outlier
    bench::Output<Scalar> a{}, b{};
    computed.step(s, a, elapsed);
    scheduled.step(s, b, elapsed);
    if (k == last_second) reused_at_last_second = scheduled.reused_covariance_ticks();
    // The known covariance is within the tolerance of the computed one, so is the gain, and the
    // state's difference scales with the innovation: an outlier's is 5 000 sigma. Its ticks are
    // judged relative to the jump it makes in the computed estimate.
    const double diff = std::fabs(static_cast<double>(a.f_i - b.f_i));
    if (k == kOutlierTick) out.outlier_jump_n = std::fabs(static_cast<double>(a.f_i) - previous_f_i);
    previous_f_i = static_cast<double>(a.f_i);
    if (k >= kOutlierTick && k < kOutlierTick + kOutlierTicks) {
      out.max_outlier_diff_n = std::max(out.max_outlier_diff_n, diff);
    } else {
      if (diff > out.max_abs_diff_n) out.worst_tick = k;
      out.max_abs_diff_n = std::max(out.max_abs_diff_n, diff);
    }
    if (a.var_f_i > Scalar(0)) {
      out.max_rel_var_diff =
          std::max(out.max_rel_var_diff, std::fabs(static_cast<double>((a.var_f_i - b.var_f_i) / a.var_f_i)));
    }
    EXPECT_EQ(a.status, b.status) << "tick " << k;
    sim.advance(40.0 * std::sin(2.0 * M_PI * 0.8 * sim.time_s()));
  }
  EXPECT_EQ(computed.reused_covariance_ticks(), 0);
  out.reused = scheduled.reused_covariance_ticks();
  out.reused_last_second = out.reused - reused_at_last_second;
  out.ticks = ticks;
  out.resets = scheduled.resets();
  EXPECT_EQ(scheduled.resets(), computed.resets());
  return out;
}

// The schedule learns only covariances that passed the filter's health check, so one taken from
// it needs no check again: with a variance limit every covariance exceeds, every tick resets the
// filter and no position is ever stored.
TEST(BenchEstimator, TheCovarianceScheduleNeverLearnsACovarianceThatFailedTheHealthCheck) {
  SystemConfig c;
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  bench::Config<double> cfg = bench_config(c);
  cfg.reuse_covariance = true;
  const double max_variance = cfg.limits.max_variance;
  cfg.limits.max_variance = 1e-30;
  bench::Estimator<double> e(cfg);
  int diverged = 0;
  for (int k = 0; k < 500; ++k) {
    const plant_sim::Measured m = sim.measure();
    const bench::Sample<double> s{m.x_r, m.xd_r, m.xdd_r, m.f_r, m.x_h, m.xd_h, m.xdd_h, m.f_i, m.valid, m.fresh};
    bench::Output<double> out{};
    e.step(s, out);
    if ((out.status & estimate_status::kDiverged) != 0U) ++diverged;
    sim.advance(0.0);
  }
  EXPECT_EQ(diverged, 499);  // every tick after the first (which initialises)
  EXPECT_EQ(e.schedule().size(), 0);
  // The same run with a limit it meets learns positions: the check above can fail.
  cfg.limits.max_variance = max_variance;
  bench::Estimator<double> healthy(cfg);
  plant_sim::Simulation sim2(plant_sim::simulation_params(c));
  for (int k = 0; k < 500; ++k) {
    const plant_sim::Measured m = sim2.measure();
    const bench::Sample<double> s{m.x_r, m.xd_r, m.xdd_r, m.f_r, m.x_h, m.xd_h, m.xdd_h, m.f_i, m.valid, m.fresh};
    bench::Output<double> out{};
    healthy.step(s, out);
    sim2.advance(0.0);
  }
  EXPECT_EQ(healthy.resets(), 0);
  EXPECT_GT(healthy.schedule().size(), 0);
}

TEST(BenchEstimator, TheCovarianceScheduleGivesTheComputedEstimateInDouble) {
  const auto r = compare<double>(5.0);
  std::printf(
      "double: max |f_i difference| %.3g N (tick %lld), at the outlier %.3g N of a %.3g N jump, var_f_i %.3g "
      "relative, reused %lld of %lld ticks\n",
      r.max_abs_diff_n, static_cast<long long>(r.worst_tick), r.max_outlier_diff_n, r.outlier_jump_n,
      r.max_rel_var_diff, static_cast<long long>(r.reused), static_cast<long long>(r.ticks));
  EXPECT_EQ(r.resets, 1);  // the stale restart
  EXPECT_LT(r.max_abs_diff_n, 1e-4);
  EXPECT_GT(r.outlier_jump_n, 1.0);
  EXPECT_LT(r.max_outlier_diff_n, 1e-4 * r.outlier_jump_n);
  EXPECT_LT(r.max_rel_var_diff, 1e-3);
  EXPECT_GT(r.reused, r.ticks * 8 / 10);
  EXPECT_GT(r.reused_last_second, 4900);  // back on the schedule after every event
}

TEST(BenchEstimator, TheCovarianceScheduleGivesTheComputedEstimateInFloat) {
  const auto r = compare<float>(5.0);
  std::printf(
      "float: max |f_i difference| %.3g N (tick %lld), at the outlier %.3g N of a %.3g N jump, var_f_i %.3g "
      "relative, reused %lld of %lld ticks\n",
      r.max_abs_diff_n, static_cast<long long>(r.worst_tick), r.max_outlier_diff_n, r.outlier_jump_n,
      r.max_rel_var_diff, static_cast<long long>(r.reused), static_cast<long long>(r.ticks));
  // Float rounds the two updates differently (Δx = P⁺ Hᵀ R⁻¹ ν sums large terms of both signs):
  // the same bound as float against double for the computed filter (firmware/run_check.sh).
  EXPECT_LT(r.max_abs_diff_n, 0.05);
  EXPECT_LT(r.max_outlier_diff_n, 1e-3 * r.outlier_jump_n);
  EXPECT_LT(r.max_rel_var_diff, 1e-2);
  EXPECT_GT(r.reused, r.ticks * 8 / 10);
  EXPECT_GT(r.reused_last_second, 4900);
}

}  // namespace
}  // namespace lucid::estimator
