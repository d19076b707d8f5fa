// SPDX-License-Identifier: MIT
// Proof that the estimator step, the control law and the plant tick never touch the heap:
// malloc is interposed for this test binary and counted while the hot path runs.
#include <gtest/gtest.h>

#include <cmath>
#include <lucid/sensor_sample_t.hpp>

#include "lucid/controller/node/estimate_pairing.hpp"
#include "lucid/estimator/node/estimate_stream.hpp"
#include "lucid/plant_sim/sample_message.hpp"

#include <cstdlib>

#include "lucid/controller/control_law.hpp"
#include "lucid/controller/supervisor.hpp"
#include "lucid/estimator/bench_setup.hpp"
#include "lucid/plant_sim/sim_setup.hpp"

extern "C" void* __libc_malloc(std::size_t size);                 // NOLINT(bugprone-reserved-identifier)
extern "C" void* __libc_calloc(std::size_t n, std::size_t size);  // NOLINT
extern "C" void* __libc_realloc(void* p, std::size_t size);       // NOLINT

namespace {
bool g_counting = false;
long g_allocations = 0;
}  // namespace

#ifndef LUCID_NO_MALLOC_HOOK
extern "C" void* malloc(std::size_t size) {
  if (g_counting) ++g_allocations;
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t n, std::size_t size) {
  if (g_counting) ++g_allocations;
  return __libc_calloc(n, size);
}
extern "C" void* realloc(void* p, std::size_t size) {
  if (g_counting) ++g_allocations;
  return __libc_realloc(p, size);
}
#endif

namespace lucid {
namespace {

TEST(NoAllocation, HookSeesAnAllocation) {
  // The check below can fail: a real allocation is counted.
  g_allocations = 0;
  g_counting = true;
  void* volatile p = std::malloc(64);
  g_counting = false;
  std::free(p);
  EXPECT_EQ(g_allocations, 1);
}

TEST(NoAllocation, HotPathsDoNotAllocate) {
  SystemConfig c;
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  estimator::bench::Estimator<double> est(estimator::bench_config(c));
  const controller::Gains<double> gains{16.0, 0.0, 300.0, 1.0, 0.08};
  const controller::Limits<double> limits{250.0, 1e5};
  controller::Supervisor<double> supervisor(
      {gains, controller::mode_bit(controller::Mode::kFFAcc) | controller::mode_bit(controller::Mode::kFull), limits,
       2e-4, 0.05, 0.02, 0.0, 5, controller::OnEstimateLoss::kDegrade, true, controller::Mode::kFull});
  double f_r = 0.0;
  g_allocations = 0;
  g_counting = true;
  for (int k = 0; k < 2000; ++k) {
    const auto m = sim.measure();
    estimator::bench::Output<double> out{};
    est.step({m.x_r, m.xd_r, m.xdd_r, m.f_r, m.x_h, m.xd_h, m.xdd_h, m.f_i, m.valid, m.fresh}, out, 1);
    const auto cmd =
        controller::compute(gains, controller::Terms{}, limits,
                            {out.xdd_h, out.xdd_r, out.xd_h, out.xd_r, out.f_i, out.fd_i, 0.0, 0.0}, f_r, 2e-4);
    controller::TickInput<double> in{};
    in.estimate_inputs = {out.xdd_h, out.xdd_r, out.xd_h, out.xd_r, out.f_i, out.fd_i, 0.0, 0.0};
    in.sensor_inputs = {m.xdd_h, m.xdd_r, m.xd_h, m.xd_r, 0.0, 0.0, 0.0, 0.0};
    in.sensor_signals_fitted = true;
    // Every supervisor path: running, a lost estimate (degraded), a fault, requests.
    in.estimate = k > 1000 && k < 1200 ? controller::EstimateHealth::kStale : controller::EstimateHealth::kOk;
    in.seq_gap = k == 1500 ? 100 : 0;
    if (k == 1700) {
      for (const auto kind :
           {controller::RequestKind::kResetFault, controller::RequestKind::kArm, controller::RequestKind::kRun}) {
        (void)supervisor.request({kind, 1, controller::Mode::kFull, gains, 0U, 0.0});
      }
    }
    const auto sup = supervisor.step(in);
    f_r = k % 2 == 0 ? cmd.f_r : sup.command.f_r;
    sim.advance(f_r);
  }
  g_counting = false;
  EXPECT_EQ(g_allocations, 0);
}

TEST(NoAllocation, EveryEstimatorModelAndTheNodeHotPathsDoNotAllocate) {
  // Each model through the estimator node's per-sample path (EstimateStream: stream guard,
  // filter step, message fill), and the controller's pairing of samples with estimates. Built
  // before counting (the rings are allocated once); only the per-sample work is counted.
  for (const char* model :
       {"bench_random_walk", "agnostic", "bench_human_model", "adaptive", "nonlinear", "robot_force"}) {
    SystemConfig c;
    c.estimator.model = model;
    plant_sim::Simulation sim(plant_sim::simulation_params(c));
    estimator::EstimateStream stream(c, 7);
    controller::EstimatePairing pairing({1000, 100000, 50, controller::plausibility(c.controller)});
    g_allocations = 0;
    g_counting = true;
    for (int k = 0; k < 2000; ++k) {
      sensor_sample_t s{};
      plant_sim::fill_sample(sim.measure(), s);
      s.seq = k;
      s.stream_id = 3;
      s.sample_utime = 1000000 + k * 200;
      const int64_t now_us = s.sample_utime;
      if (stream.on_sample(s, now_us, now_us) != estimator::EstimateStream::Action::kNew) ++g_allocations;
      pairing.on_new_sample(s, now_us, now_us, 0);
      (void)pairing.on_estimate(stream.estimate(), 3, k, now_us);
      controller::EstimatePairing::Due due{};
      while (pairing.pop_due(due)) {
        bool mismatch = false;
        (void)pairing.estimate_for(due.stored.sample, mismatch);
      }
      sim.advance(std::sin(1e-3 * k));
    }
    g_counting = false;
    EXPECT_EQ(g_allocations, 0) << model;
    EXPECT_EQ(stream.stats().estimates, 2000) << model;
  }
}

}  // namespace
}  // namespace lucid
