// SPDX-License-Identifier: MIT
// The predefined studies of `lucid sweep --study` (scripts/bench transparency, sensitivity).
#include "lucid/tools/studies.hpp"

#include <algorithm>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "lucid/tools/closed_loop.hpp"
#include "lucid/tools/parallel.hpp"

namespace lucid::tools {

namespace {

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

int transparency_study(const SystemConfig& base, int seeds, double goal, unsigned threads) {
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
  std::vector<SystemConfig> configs;
  configs.reserve(jobs.size());
  for (const auto& j : jobs) {
    SystemConfig c = base;
    conditions[j.condition].apply(c);
    c.controller.mode = j.mode < 0 ? "disabled" : modes[static_cast<std::size_t>(j.mode)];
    c.plant_sim.seed = j.seed;
    validate(c);
    configs.push_back(c);
  }
  std::vector<ClosedLoopMetrics> metrics(jobs.size());
  const auto errors =
      run_parallel(jobs.size(), threads, [&](std::size_t k) { metrics[k] = run_closed_loop(configs[k]); });
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    if (!errors[k].empty()) throw ConfigError(conditions[jobs[k].condition].key + ": " + errors[k]);
  }
  std::vector<std::vector<Cell>> cells(conditions.size(), std::vector<Cell>(modes.size()));
  std::vector<double> passive(conditions.size() * static_cast<std::size_t>(seeds + 1), 0.0);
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
}

int sensitivity_report(const SystemConfig& base, const std::vector<SensitivityResult>& results, double linear_over,
                       double robust_under, double score_from_s) {
  const auto conditions = thesis_conditions();
  const auto models = sensitivity_models();
  if (results.size() != conditions.size() * models.size()) {
    throw ConfigError("sweep --study thesis: " + std::to_string(results.size()) + " of " +
                      std::to_string(conditions.size() * models.size()) + " cases ran: no report");
  }
  std::printf(
      "estimator RMSE of f_i per condition, N (%% of the RMS human force %.1f N); robot passive, %g s\n"
      "simulated at %g Hz with the configured sensor noise, scored from %g s:\n\n",
      results[0].rms_f_h_n, base.plant_sim.duration_s, base.loop.rate_hz, score_from_s);
  std::printf("| %-16s | %-28s |", "group", "condition");
  for (const auto& m : models) std::printf(" %-18s |", m.name.c_str());
  std::printf("\n|%s|%s|", std::string(18, '-').c_str(), std::string(30, '-').c_str());
  for (std::size_t m = 0; m < models.size(); ++m) std::printf("%s|", std::string(20, '-').c_str());
  std::printf("\n");
  int hard = 0, met = 0;
  double worst_robust = 0.0;
  for (std::size_t c = 0; c < conditions.size(); ++c) {
    std::printf("| %-16s | %-28s |", conditions[c].group.c_str(), conditions[c].name.c_str());
    double linear_worst = 0.0, robust_worst = 0.0;
    for (std::size_t m = 0; m < models.size(); ++m) {
      const auto& r = results[c * models.size() + m];
      std::printf(" %7.3f (%6.2f %%) |", r.rmse_n, r.percent);
      if (models[m].robust) {
        robust_worst = std::max(robust_worst, r.percent);
      } else {
        linear_worst = std::max(linear_worst, r.percent);
      }
    }
    std::printf("\n");
    if (linear_worst > linear_over) {
      ++hard;
      worst_robust = std::max(worst_robust, robust_worst);
      if (robust_worst < robust_under) ++met;
    }
  }
  std::printf(
      "\ngoal: in the %d conditions where a linear filter exceeds %g %%, every robust model under %g %%: "
      "%s (%d of %d; worst robust %.2f %%)\n",
      hard, linear_over, robust_under, met == hard ? "met" : "NOT met", met, hard, worst_robust);
  std::printf(
      "RESULT sensitivity conditions=%zu models=%zu hard_conditions=%d goal_met_conditions=%d "
      "worst_robust_pct_in_hard=%.3f goal_met=%d",
      conditions.size(), models.size(), hard, met, worst_robust, met == hard ? 1 : 0);
  for (std::size_t m = 0; m < models.size(); ++m) {
    double worst = 0.0;
    for (std::size_t c = 0; c < conditions.size(); ++c) worst = std::max(worst, results[c * models.size() + m].percent);
    std::printf(" %s_worst_pct=%.3f", models[m].name.c_str(), worst);
  }
  std::printf("\n");
  return 0;
}

}  // namespace lucid::tools
