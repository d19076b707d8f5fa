// SPDX-License-Identifier: MIT
#include "lucid/tools/sensitivity.hpp"

#include <cmath>
#include <memory>

#include "lucid/estimator/any_estimator.hpp"
#include "lucid/plant_sim/sim_setup.hpp"

namespace lucid::tools {

std::vector<SensitivityCondition> thesis_conditions() {
  using C = SystemConfig;
  std::vector<SensitivityCondition> out;
  out.push_back({"nominal", "nominal", [](C&, C&) {}});
  // Human-force model (Figs. 3.5-3.9): only the linear filter with the human model uses it.
  out.push_back({"human model", "offset +10 N", [](C&, C& m) { m.estimator.human_model_offset_n = 10.0; }});
  out.push_back({"human model", "amplitude x1.5", [](C&, C& m) {
                   for (auto& a : m.estimator.human_model_amplitudes_n) a *= 1.5;
                 }});
  out.push_back({"human model", "delay 25 % of the period", [](C&, C& m) {
                   // The model lags by a quarter of the slowest period (0.5 s at 0.5 Hz).
                   const double lag_s = 0.25 / m.estimator.human_model_frequencies_hz.front();
                   auto& ph = m.estimator.human_model_phases_rad;
                   for (std::size_t k = 0; k < ph.size(); ++k) {
                     ph[k] -= 2.0 * M_PI * m.estimator.human_model_frequencies_hz[k] * lag_s;
                   }
                 }});
  out.push_back({"human model", "frequency x1.25", [](C&, C& m) {
                   for (auto& f : m.estimator.human_model_frequencies_hz) f *= 1.25;
                 }});
  out.push_back({"human model", "slow part only", [](C&, C& m) {
                   m.estimator.human_model_amplitudes_n.resize(1);
                   m.estimator.human_model_frequencies_hz.resize(1);
                   m.estimator.human_model_phases_rad.resize(1);
                 }});
  // Measurement delay (Figs. 3.10/3.11): all channels late, the filters unaware.
  out.push_back({"delay", "all measurements 10 ms late", [](C& p, C&) { p.sensors.delay_s = 0.010; }});
  // Stiffness (Figs. 3.12-3.17): the strap differs from the model's K.
  for (const double f : {0.5, 1.5, 2.5}) {
    char name[32];
    std::snprintf(name, sizeof name, "K x%.1f", f);
    out.push_back({"stiffness", name, [f](C& p, C&) { p.coupling.stiffness_n_per_m *= f; }});
  }
  for (const char* shape : {"cubic", "quintic", "log"}) {
    out.push_back(
        {"nonlinear strap", std::string(shape) + " spring", [shape](C& p, C&) { p.coupling.spring = shape; }});
  }
  // Masses (Figs. 3.18/3.19) and unmodelled damping (Fig. 3.20).
  out.push_back({"mass", "robot mass x1.2", [](C& p, C&) { p.robot.mass_kg *= 1.2; }});
  out.push_back({"mass", "human mass x1.5", [](C& p, C&) { p.human.mass_kg *= 1.5; }});
  out.push_back({"damping", "unmodelled damping", [](C&, C& m) { m.coupling.damping_n_s_per_m = 0.0; }});
  return out;
}

std::vector<SensitivityModel> sensitivity_models() {
  using C = SystemConfig;
  return {
      {"linear", false, [](C& m, const C&) { m.estimator.model = "bench_random_walk"; }},
      {"linear_human_model", false, [](C& m, const C&) { m.estimator.model = "bench_human_model"; }},
      {"agnostic", true,
       [](C& m, const C&) {
         m.estimator.model = "agnostic";
         m.controller.signal_source = "sensor";
       }},
      {"adaptive", true, [](C& m, const C&) { m.estimator.model = "adaptive"; }},
      {"nonlinear", true,
       [](C& m, const C& p) {
         // The strap's shape is known (its parameters adapt): the premise of this model.
         m.estimator.model = "nonlinear";
         m.estimator.spring_model = p.coupling.spring;
       }},
  };
}

SensitivityResult run_sensitivity(const SystemConfig& base, const SensitivityCondition& condition,
                                  const SensitivityModel& model, double score_from_s) {
  SystemConfig plant = base;
  SystemConfig est = base;
  condition.apply(plant, est);
  model.configure(est, plant);
  validate(plant);
  validate(est);
  plant_sim::Simulation sim(plant_sim::simulation_params(plant));
  const std::unique_ptr<estimator::AnyEstimator> e = estimator::make_estimator(est);
  estimator::AnyOutput out{};
  double se = 0.0, sh = 0.0;
  int64_t n = 0;
  const auto ticks = static_cast<int64_t>(std::llround(plant.plant_sim.duration_s * plant.loop.rate_hz));
  for (int64_t k = 0; k < ticks; ++k) {
    const auto m = sim.measure();
    const auto truth = sim.truth();
    e->step({m.x_r, m.xd_r, m.xdd_r, m.f_r, m.x_h, m.xd_h, m.xdd_h, m.f_i, m.valid, m.fresh}, 1, out);
    if (truth.t_s >= score_from_s) {
      const double err = std::isfinite(out.f_i) ? out.f_i - truth.out.f_i : 1e6;
      se += err * err;
      sh += truth.f_h * truth.f_h;
      ++n;
    }
    sim.advance(0.0);  // robot passive: the thesis's estimator study ran with the controllers off
  }
  SensitivityResult r;
  const double count = static_cast<double>(std::max<int64_t>(n, 1));
  r.rmse_n = std::sqrt(se / count);
  r.rms_f_h_n = std::sqrt(sh / count);
  r.percent = 100.0 * r.rmse_n / r.rms_f_h_n;
  return r;
}

}  // namespace lucid::tools
