// SPDX-License-Identifier: MIT
#include "lucid/tools/closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include "lucid/analysis/run_stats.hpp"
#include "lucid/controller/setup.hpp"
#include "lucid/estimator/any_estimator.hpp"
#include "lucid/plant_sim/sim_setup.hpp"
#include "lucid/tools/closed_loop_tick.hpp"

namespace lucid::tools {

ClosedLoopMetrics run_closed_loop(const SystemConfig& c, const std::function<void(const TickRecord&)>& observer,
                                  const ClosedLoopOptions& options) {
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  const std::unique_ptr<estimator::AnyEstimator> est = estimator::make_estimator(c, {options.reuse_covariance});
  // A simulation: it starts in controller.mode as soon as the inputs are healthy, exactly as
  // lucid-controller does with controller.autostart = true.
  SystemConfig autostart = c;
  autostart.controller.autostart = true;
  controller::Supervisor<double> supervisor(controller::supervisor_config(autostart));
  const ControlInputOptions inputs = control_input_options(c);
  const auto total = static_cast<int64_t>(std::llround(c.plant_sim.duration_s * c.loop.rate_hz));

  ClosedLoopMetrics m;
  analysis::RunStats f_i, f_h, err_stats, step, fb_force;
  double previous_f_r = 0.0;
  bool in_safe_stop = false;
  for (int64_t k = 0; k < total; ++k) {
    const auto meas = sim.measure();
    const auto truth = sim.truth();
    estimator::AnyOutput e{};
    est->step(estimator_sample(meas), 1, e);
    const controller::TickOutput<double> out = supervisor.step(control_input(inputs, meas, e));
    const controller::Command<double>& cmd = out.command;
    if (cmd.flags & controller::flag::kSaturated) ++m.saturated;
    const bool safe_stop = (cmd.flags & controller::flag::kSafeStop) != 0U;
    if (safe_stop && !in_safe_stop) ++m.safe_stops;  // safe stops begun, as lucid-controller counts them
    in_safe_stop = safe_stop;
    if (controller::is_running(out.mode)) ++m.running_ticks;

    const double err = e.f_i - truth.out.f_i;
    if (truth.t_s >= c.plant_sim.metrics_start_s) {  // the same window as lucid-plant-sim's metrics
      f_i.add(truth.out.f_i);
      f_h.add(truth.f_h);
      err_stats.add(err);
      step.add(cmd.f_r - previous_f_r);
      fb_force.add(cmd.f_fb_force);
    }
    previous_f_r = cmd.f_r;
    if (observer) {
      observer({k,
                truth.t_s,
                truth.out.f_i,
                e.f_i,
                truth.f_h,
                cmd.f_r,
                truth.state.x_r,
                truth.state.x_h,
                static_cast<int>(out.mode),
                cmd.flags,
                {meas.x_r, meas.xd_r, meas.xdd_r, meas.f_r, meas.x_h, meas.xd_h, meas.xdd_h, meas.f_i}});
    }
    sim.advance(cmd.f_r);
    ++m.ticks;
  }
  // An empty window (metrics_start_s past the end) reports zeros, as before.
  const auto rms = [](const analysis::RunStats& s) { return s.count() > 0 ? s.rms() : 0.0; };
  m.rms_f_i_n = rms(f_i);
  m.rms_f_h_n = rms(f_h);
  m.estimate_rmse_n = rms(err_stats);
  m.rms_f_r_step_n = rms(step);
  m.rms_f_fb_force_n = rms(fb_force);
  m.max_abs_f_i_n = f_i.max_abs();
  m.estimate_max_abs_error_n = err_stats.max_abs();
  return m;
}

}  // namespace lucid::tools
