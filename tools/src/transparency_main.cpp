// SPDX-License-Identifier: MIT
// lucid-transparency: the transparency benchmark (scripts/bench transparency). For each
// condition and controller mode: RMS f_i with control / RMS f_i with the robot passive, same
// human force and seed (the baseline is measured in the same run), the estimated force in the
// loop, averaged over seeds. Ends with one `RESULT transparency ...` line.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <functional>
#include <future>
#include <string>
#include <vector>

#include "lucid/common/config.hpp"
#include "lucid/common/process.hpp"
#include "lucid/tools/closed_loop.hpp"

namespace {

using lucid::SystemConfig;

struct Condition {
  std::string key;    ///< RESULT key suffix
  std::string label;  ///< table row
  std::function<void(SystemConfig&)> apply;
};

/// The bench condition: 100 Hz second-order actuator, ±250 N, IMU at 400 Hz with
/// noise (the defaults), 1 ms measurement delay.
void bench(SystemConfig& c) {
  c.actuator.bandwidth_hz = 100.0;
  c.actuator.force_limit_n = 250.0;
  c.sensors.delay_s = 0.001;
}

struct Cell {
  double ratio = 0.0;
  double estimate_rmse_n = 0.0;
  int64_t saturated = 0;
};

}  // namespace

int main(int argc, char** argv) {
  return lucid::run_process("lucid-transparency", [&] {
    CLI::App app{
        "lucid-transparency: transparency ratio per condition and controller mode (scripts/bench transparency)"};
    SystemConfig base;
    lucid::CliConfig cli(app, base, lucid::all_sections());
    int seeds = 3;
    double goal = 0.03;
    app.add_option("--seeds", seeds, "average over seeds 1..N")->check(CLI::Range(1, 100))->capture_default_str();
    app.add_option("--goal", goal, "transparency goal for the full controller on the bench condition")
        ->capture_default_str();
    lucid::parse_command_line(app, argc, argv);
    cli.resolve();

    const std::vector<Condition> conditions = {
        {"ideal", "ideal actuator, no delay", [](SystemConfig&) {}},
        {"bench", "bench: 100 Hz actuator, 1 ms delay, +-250 N", bench},
        {"actuator30", "bench + 30 Hz actuator (Fig. 3.22)",
         [](SystemConfig& c) {
           bench(c);
           c.actuator.bandwidth_hz = 30.0;
         }},
        {"delay10", "bench + 10 ms delay (Fig. 3.26)",
         [](SystemConfig& c) {
           bench(c);
           c.sensors.delay_s = 0.010;
         }},
        {"heavy", "bench + m_r = 160 kg (saturation, Fig. 3.23)",
         [](SystemConfig& c) {
           bench(c);
           c.robot.mass_kg = 160.0;
         }},
        {"thesis_gains", "bench, gains K_pf 1, K_df 0.08 (before tuning)",
         [](SystemConfig& c) {
           bench(c);
           c.controller.kp_force = 1.0;
           c.controller.kd_force_s = 0.08;
         }},
    };
    const std::vector<std::string> modes = {"ff", "ff_acc", "full"};

    // Every run (condition x mode-or-passive x seed) in parallel.
    struct Job {
      std::size_t condition;
      int mode;  // -1: passive
      int seed;
    };
    std::vector<Job> jobs;
    for (std::size_t i = 0; i < conditions.size(); ++i) {
      for (int m = -1; m < static_cast<int>(modes.size()); ++m) {
        for (int s = 1; s <= seeds; ++s) jobs.push_back({i, m, s});
      }
    }
    std::vector<std::future<lucid::tools::ClosedLoopMetrics>> results;
    results.reserve(jobs.size());
    for (const auto& j : jobs) {
      SystemConfig c = base;
      conditions[j.condition].apply(c);
      c.controller.mode = j.mode < 0 ? "disabled" : modes[static_cast<std::size_t>(j.mode)];
      c.plant_sim.seed = j.seed;
      lucid::validate(c);
      results.push_back(std::async(std::launch::async, [c] { return lucid::tools::run_closed_loop(c); }));
    }
    std::vector<std::vector<Cell>> cells(conditions.size(), std::vector<Cell>(modes.size()));
    std::vector<double> passive(conditions.size() * static_cast<std::size_t>(seeds + 1), 0.0);
    std::vector<lucid::tools::ClosedLoopMetrics> metrics;
    metrics.reserve(results.size());
    for (auto& r : results) metrics.push_back(r.get());
    for (std::size_t k = 0; k < jobs.size(); ++k) {
      if (jobs[k].mode < 0)
        passive[jobs[k].condition * static_cast<std::size_t>(seeds + 1) + jobs[k].seed] = metrics[k].rms_f_i_n;
    }
    for (std::size_t k = 0; k < jobs.size(); ++k) {
      const auto& j = jobs[k];
      if (j.mode < 0) continue;
      Cell& cell = cells[j.condition][static_cast<std::size_t>(j.mode)];
      const double p = passive[j.condition * static_cast<std::size_t>(seeds + 1) + j.seed];
      cell.ratio += metrics[k].rms_f_i_n / p / seeds;
      cell.estimate_rmse_n += metrics[k].estimate_rmse_n / seeds;
      cell.saturated += metrics[k].saturated;
    }

    std::printf(
        "transparency ratio = RMS f_i controlled / RMS f_i passive (same human force and seed),\n"
        "estimated force in the loop, IMU %g Hz with noise, mean of seeds 1..%d, %g s each (from %g s):\n\n",
        base.sensors.imu_rate_hz, seeds, base.plant_sim.duration_s, base.plant_sim.metrics_start_s);
    std::printf("| %-48s | %8s | %8s | %8s | %12s | %10s |\n", "condition", "FF", "FF+acc", "full", "est. RMSE N",
                "saturated");
    std::printf("|%s|%s|%s|%s|%s|%s|\n", std::string(50, '-').c_str(), std::string(10, '-').c_str(),
                std::string(10, '-').c_str(), std::string(10, '-').c_str(), std::string(14, '-').c_str(),
                std::string(12, '-').c_str());
    for (std::size_t i = 0; i < conditions.size(); ++i) {
      const auto& row = cells[i];
      std::printf("| %-48s | %8.4f | %8.4f | %8.4f | %12.3f | %10lld |\n", conditions[i].label.c_str(), row[0].ratio,
                  row[1].ratio, row[2].ratio, row[2].estimate_rmse_n, static_cast<long long>(row[2].saturated));
    }
    const double full_bench = cells[1][2].ratio;
    std::printf("\ngoal: full controller on the bench condition <= %g: %s (%.4f, %.1f %% of the force removed)\n", goal,
                full_bench <= goal ? "met" : "NOT met", full_bench, 100.0 * (1.0 - full_bench));
    std::printf("RESULT transparency");
    for (std::size_t i = 0; i < conditions.size(); ++i) {
      for (std::size_t m = 0; m < modes.size(); ++m) {
        std::printf(" %s_%s=%.5f", conditions[i].key.c_str(), modes[m].c_str(), cells[i][m].ratio);
      }
    }
    std::printf(" goal=%g goal_met=%d seeds=%d\n", goal, full_bench <= goal ? 1 : 0, seeds);
    return 0;
  });
}
