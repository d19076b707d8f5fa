// SPDX-License-Identifier: MIT
// lucid-sensitivity: the thesis's estimator sensitivity study (scripts/bench sensitivity).
// Prints the RMSE of each model per condition, absolute and in % of the RMS human force (a
// table like the thesis's Fig. 3.28), and checks the goal: wherever a linear filter exceeds 20 %,
// every robust model stays under 5 %. Ends with one `RESULT sensitivity ...` line.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "lucid/common/config.hpp"
#include "lucid/common/process.hpp"
#include "lucid/tools/sensitivity.hpp"

int main(int argc, char** argv) {
  return lucid::run_process("lucid-sensitivity", [&] {
    CLI::App app{"lucid-sensitivity: estimator RMSE per model and condition (thesis §3.2.1, Fig. 3.28)"};
    lucid::SystemConfig base;
    lucid::CliConfig cli(app, base, lucid::all_sections());
    double linear_over = 20.0, robust_under = 5.0, score_from_s = 1.0;
    unsigned threads = std::max(1U, std::thread::hardware_concurrency());
    app.add_option("--linear-over", linear_over, "goal: conditions where a linear filter exceeds this % ...")
        ->capture_default_str();
    app.add_option("--robust-under", robust_under, "... must keep every robust model under this %")
        ->capture_default_str();
    app.add_option("--score-from", score_from_s, "score from this time [s] (the filters' start-up is skipped)")
        ->capture_default_str();
    app.add_option("--threads", threads, "parallel runs")->check(CLI::Range(1U, 256U))->capture_default_str();
    lucid::parse_command_line(app, argc, argv);
    cli.resolve();

    const auto conditions = lucid::tools::thesis_conditions();
    const auto models = lucid::tools::sensitivity_models();
    const std::size_t cells = conditions.size() * models.size();
    std::vector<lucid::tools::SensitivityResult> results(cells);
    std::vector<std::string> errors(cells);
    std::atomic<std::size_t> next{0};
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < threads; ++t) {
      pool.emplace_back([&] {
        for (std::size_t i = next++; i < cells; i = next++) {
          try {
            results[i] = lucid::tools::run_sensitivity(base, conditions[i / models.size()], models[i % models.size()],
                                                       score_from_s);
          } catch (const std::exception& e) {
            errors[i] = e.what();
          }
        }
      });
    }
    for (auto& t : pool) t.join();
    for (std::size_t i = 0; i < cells; ++i) {
      if (!errors[i].empty()) {
        throw lucid::ConfigError(conditions[i / models.size()].name + " / " + models[i % models.size()].name + ": " +
                                 errors[i]);
      }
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
      for (std::size_t c = 0; c < conditions.size(); ++c)
        worst = std::max(worst, results[c * models.size() + m].percent);
      std::printf(" %s_worst_pct=%.3f", models[m].name.c_str(), worst);
    }
    std::printf("\n");
    return 0;
  });
}
