// SPDX-License-Identifier: MIT
#include "lucid/tools/closed_loop.hpp"

#include <algorithm>
#include <cmath>

#include "lucid/controller/control_law.hpp"
#include "lucid/estimator/bench_setup.hpp"
#include "lucid/plant_sim/sim_setup.hpp"

namespace lucid::tools {

namespace {
controller::Terms terms_for(const std::string& mode) {
  if (mode == "ff") return {true, false, false};
  if (mode == "ff_acc") return {true, true, false};
  if (mode == "full") return {true, true, true};
  return {false, false, false};
}
}  // namespace

ClosedLoopMetrics run_closed_loop(const SystemConfig& c, const std::function<void(const TickRecord&)>& observer) {
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  estimator::bench::Estimator<double> est(estimator::bench_config(c));
  const controller::Gains<double> gains{c.robot.mass_kg, c.controller.kp_acc_kg, c.controller.ki_acc_n_s_per_m,
                                        c.controller.kp_force, c.controller.kd_force_s};
  const controller::Limits<double> limits{c.actuator.force_limit_n, c.controller.slew_rate_n_per_s};
  const controller::Terms terms = terms_for(c.controller.mode);
  const bool zero_force = c.controller.mode == "disabled";
  const bool estimate_signals = c.controller.signal_source == "estimate";
  const double dt = 1.0 / c.loop.rate_hz;
  const auto total = static_cast<int64_t>(std::llround(c.plant_sim.duration_s * c.loop.rate_hz));

  ClosedLoopMetrics m;
  double sum_fi = 0.0, sum_fh = 0.0, sum_err = 0.0;
  double previous_f_r = 0.0;
  double sum_step = 0.0, sum_fb_force = 0.0;
  for (int64_t k = 0; k < total; ++k) {
    const auto meas = sim.measure();
    const auto truth = sim.truth();
    estimator::bench::Output<double> e{};
    est.step(
        {meas.x_r, meas.xd_r, meas.xdd_r, meas.f_r, meas.x_h, meas.xd_h, meas.xdd_h, meas.f_i, meas.valid, meas.fresh},
        e);
    controller::Inputs<double> in{};
    if (estimate_signals) {
      in = {e.xdd_h, e.xdd_r, e.xd_h, e.xd_r, e.f_i, e.fd_i, 0.0, 0.0};
    } else {
      in = {meas.xdd_h, meas.xdd_r, meas.xd_h, meas.xd_r, e.f_i, e.fd_i, 0.0, 0.0};
    }
    controller::Command<double> cmd{};
    if (!zero_force) cmd = controller::compute(gains, terms, limits, in, previous_f_r, dt);
    sum_step += (cmd.f_r - previous_f_r) * (cmd.f_r - previous_f_r);
    sum_fb_force += cmd.f_fb_force * cmd.f_fb_force;
    previous_f_r = cmd.f_r;
    if (cmd.flags & controller::flag::kSaturated) ++m.saturated;
    if (cmd.flags & controller::flag::kSafeStop) ++m.safe_stops;

    const double err = e.f_i - truth.out.f_i;
    sum_fi += truth.out.f_i * truth.out.f_i;
    sum_fh += truth.f_h * truth.f_h;
    sum_err += err * err;
    m.max_abs_f_i_n = std::max(m.max_abs_f_i_n, std::fabs(truth.out.f_i));
    m.estimate_max_abs_error_n = std::max(m.estimate_max_abs_error_n, std::fabs(err));
    if (observer) {
      observer({k, truth.t_s, truth.out.f_i, e.f_i, truth.f_h, cmd.f_r, truth.state.x_r, truth.state.x_h});
    }
    sim.advance(cmd.f_r);
    ++m.ticks;
  }
  const double n = static_cast<double>(std::max<int64_t>(m.ticks, 1));
  m.rms_f_i_n = std::sqrt(sum_fi / n);
  m.rms_f_h_n = std::sqrt(sum_fh / n);
  m.estimate_rmse_n = std::sqrt(sum_err / n);
  m.rms_f_r_step_n = std::sqrt(sum_step / n);
  m.rms_f_fb_force_n = std::sqrt(sum_fb_force / n);
  return m;
}

}  // namespace lucid::tools
