// SPDX-License-Identifier: MIT
// lucid-bench-sim-speed (scripts/bench sim-speed): what one tick of the in-process closed loop
// (lucid::tools::run_closed_loop, as lucid-closed-loop, lucid sweep and the gtest closed loops
// run it) costs, and where it goes. Google Benchmark, one iteration = every tick of a run:
//   closed_loop     run_closed_loop over the configured run (metrics included)
//   closed_loop_schedule  the same with ClosedLoopOptions::reuse_covariance (bench model only)
//   plant           lucid-plant-sim's Simulation: measure(), truth(), advance() on the
//                   commands the closed loop gave, so the same trajectory
//   estimator       estimator.model's step (make_estimator, as lucid-estimator) on the samples
//   estimator_schedule  the bench filter with the board's covariance schedule (bench model only)
//   controller      the supervisor and control law (Supervisor::step) on the inputs it got
// The parts' inputs are recorded once, untimed, and checked to reproduce the closed loop's own
// estimates and commands exactly, so every part is timed on what it really saw.
// Usage: lucid-bench-sim-speed [--section.key VALUE ...] [--benchmark_* flags]

#include <benchmark/benchmark.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "lucid/common/process.hpp"
#include "lucid/config/config.hpp"
#include "lucid/controller/setup.hpp"
#include "lucid/estimator/any_estimator.hpp"
#include "lucid/estimator/bench_config.hpp"
#include "lucid/estimator/bench_setup.hpp"
#include "lucid/plant_sim/sim_setup.hpp"
#include "lucid/tools/closed_loop.hpp"
#include "lucid/tools/closed_loop_tick.hpp"

namespace {

namespace est = lucid::estimator;
namespace ctl = lucid::controller;
namespace tools = lucid::tools;

/// What each part saw over one closed-loop run.
struct Recording {
  lucid::SystemConfig config;
  std::vector<double> commands_n;  // f_r the closed loop applied, per tick
  std::vector<est::bench::Sample<double>> samples;
  std::vector<ctl::TickInput<double>> control_inputs;
};

Recording& recording() {
  static Recording r;
  return r;
}

lucid::SystemConfig autostarted(lucid::SystemConfig c) {  // as run_closed_loop runs the supervisor
  c.controller.autostart = true;
  return c;
}

/// Records the parts' inputs; throws if replaying them does not give the closed loop's own run.
void record(const lucid::SystemConfig& c) {
  Recording& r = recording();
  r.config = c;
  std::vector<double> estimates_n;
  (void)tools::run_closed_loop(c, [&](const tools::TickRecord& t) {
    r.commands_n.push_back(t.f_r);
    estimates_n.push_back(t.f_i_est);
  });
  lucid::plant_sim::Simulation sim(lucid::plant_sim::simulation_params(c));
  const std::unique_ptr<est::AnyEstimator> e = est::make_estimator(c);
  ctl::Supervisor<double> supervisor(ctl::supervisor_config(autostarted(c)));
  const tools::ControlInputOptions options = tools::control_input_options(c);
  for (std::size_t k = 0; k < r.commands_n.size(); ++k) {
    const auto meas = sim.measure();
    r.samples.push_back(tools::estimator_sample(meas));
    est::AnyOutput out{};
    e->step(r.samples.back(), 1, out);
    r.control_inputs.push_back(tools::control_input(options, meas, out));
    const double f_r = supervisor.step(r.control_inputs.back()).command.f_r;
    const bool same_estimate = out.f_i == estimates_n[k] || (out.f_i != out.f_i && estimates_n[k] != estimates_n[k]);
    if (!same_estimate || f_r != r.commands_n[k]) {
      throw std::runtime_error("the recording does not reproduce the closed loop at tick " + std::to_string(k));
    }
    sim.advance(r.commands_n[k]);
  }
}

void set_ticks(benchmark::State& state, std::size_t ticks) {
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(ticks));
  state.counters["ticks"] = static_cast<double>(ticks);
}

void closed_loop(benchmark::State& state, bool reuse_covariance) {
  const Recording& r = recording();
  int64_t ticks = 0;
  for (auto _ : state) {
    const tools::ClosedLoopMetrics m = tools::run_closed_loop(r.config, {}, {reuse_covariance});
    benchmark::DoNotOptimize(m.rms_f_i_n);
    ticks = m.ticks;
  }
  set_ticks(state, static_cast<std::size_t>(ticks));
  state.counters["rate_hz"] = r.config.loop.rate_hz;
}
void bm_closed_loop(benchmark::State& state) { closed_loop(state, false); }
void bm_closed_loop_schedule(benchmark::State& state) { closed_loop(state, true); }

void bm_plant(benchmark::State& state) {
  const Recording& r = recording();
  const lucid::plant_sim::SimulationParams params = lucid::plant_sim::simulation_params(r.config);
  for (auto _ : state) {
    lucid::plant_sim::Simulation sim(params);
    for (const double f_r : r.commands_n) {
      const auto meas = sim.measure();
      const auto truth = sim.truth();
      benchmark::DoNotOptimize(meas.x_r);
      benchmark::DoNotOptimize(truth.out.f_i);
      sim.advance(f_r);
    }
  }
  set_ticks(state, r.commands_n.size());
}

void estimator(benchmark::State& state, bool reuse_covariance) {
  const Recording& r = recording();
  const std::unique_ptr<est::AnyEstimator> e = est::make_estimator(r.config, {reuse_covariance});
  est::AnyOutput out{};
  for (auto _ : state) {
    e->restart();
    for (const auto& s : r.samples) {
      e->step(s, 1, out);
      benchmark::DoNotOptimize(out.f_i);
    }
  }
  set_ticks(state, r.samples.size());
}
void bm_estimator(benchmark::State& state) { estimator(state, false); }

void bm_estimator_schedule(benchmark::State& state) {
  estimator(state, true);
  // On how many of the samples the schedule supplied the covariance, untimed.
  const Recording& r = recording();
  est::bench::Config<double> cfg = est::bench_config(r.config);
  cfg.reuse_covariance = true;
  est::bench::Estimator<double> e(cfg);
  est::bench::Output<double> out{};
  for (const auto& s : r.samples) e.step(s, out);
  state.counters["reused_share"] =
      static_cast<double>(e.reused_covariance_ticks()) / static_cast<double>(r.samples.size());
}

void bm_controller(benchmark::State& state) {
  const Recording& r = recording();
  const ctl::SupervisorConfig<double> config = ctl::supervisor_config(autostarted(r.config));
  for (auto _ : state) {
    state.PauseTiming();
    auto supervisor = std::make_unique<ctl::Supervisor<double>>(config);
    state.ResumeTiming();
    for (const auto& in : r.control_inputs) {
      const ctl::TickOutput<double> out = supervisor->step(in);
      benchmark::DoNotOptimize(out.command.f_r);
    }
  }
  set_ticks(state, r.control_inputs.size());
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);  // takes the --benchmark_* flags, leaves the rest
  return lucid::run_process("lucid-bench-sim-speed", [&] {
    CLI::App app{"lucid-bench-sim-speed: the in-process closed loop's cost per tick, and its parts."};
    lucid::SystemConfig config;
    lucid::CliConfig cli_config(app, config, lucid::all_sections());
    lucid::parse_command_line(app, argc, argv);
    cli_config.resolve();
    record(config);
    benchmark::RegisterBenchmark("closed_loop", bm_closed_loop)->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark("plant", bm_plant)->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark("estimator", bm_estimator)->Unit(benchmark::kMillisecond);
    const std::string& model = config.estimator.model;
    if (model == "bench_random_walk") {  // the one model make_estimator runs as bench::Estimator
      benchmark::RegisterBenchmark("estimator_schedule", bm_estimator_schedule)->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark("closed_loop_schedule", bm_closed_loop_schedule)->Unit(benchmark::kMillisecond);
    }
    benchmark::RegisterBenchmark("controller", bm_controller)->Unit(benchmark::kMillisecond);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
  });
}
