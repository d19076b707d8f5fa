// SPDX-License-Identifier: MIT
#pragma once
// The thesis's estimator sensitivity study (§3.2.1, Fig. 3.28) in simulation: for each
// condition the true bench differs from what the estimators assume (human-force model, delays,
// stiffness, nonlinear straps, masses, damping); every model runs open loop (robot passive,
// the human drags it) over the same simulated run, and its interaction-force RMSE is scored.
// Pure computation, no I/O: the benchmark and `lucid sweep` print it.

#include <functional>
#include <string>
#include <vector>

#include "lucid/config/config.hpp"

namespace lucid::tools {

struct SensitivityCondition {
  std::string group;  ///< e.g. "human model", "stiffness"
  std::string name;   ///< e.g. "K x2.5"
  /// Changes the true bench (`plant`) and/or what the estimators assume (`model`).
  std::function<void(SystemConfig& plant, SystemConfig& model)> apply;
};

/// The estimators compared. `linear` and `linear_human_model` are the thesis's linear filters
/// (without / with the human-force model); the others are lucid's robust models.
struct SensitivityModel {
  std::string name;
  bool robust;
  std::function<void(SystemConfig& model, const SystemConfig& plant)> configure;
};

[[nodiscard]] std::vector<SensitivityCondition> thesis_conditions();
[[nodiscard]] std::vector<SensitivityModel> sensitivity_models();

struct SensitivityResult {
  double rmse_n = 0.0;
  double rms_f_h_n = 0.0;  ///< RMS of the human force over the scored window
  double percent = 0.0;    ///< rmse / rms_f_h * 100
};

/// One open-loop run: `base` with the condition applied, the model configured; scored from
/// `score_from_s` to the end of base.plant_sim.duration_s.
[[nodiscard]] SensitivityResult run_sensitivity(const SystemConfig& base, const SensitivityCondition& condition,
                                                const SensitivityModel& model, double score_from_s = 1.0);

}  // namespace lucid::tools
