// SPDX-License-Identifier: MIT
#pragma once
// The predefined studies of `lucid sweep --study` (and so of scripts/bench):
//   transparency: for each condition and controller mode, RMS f_i with control / RMS f_i with
//     the robot passive, same human force and seed (the baseline measured in the same run), the
//     estimated force in the loop, averaged over seeds; ends with one `RESULT transparency` line.
//   thesis: the estimator sensitivity study (thesis §3.2.1, Fig. 3.28), run as a resumable sweep;
//     sensitivity_report() prints its table and goal and ends with one `RESULT sensitivity` line.

#include <vector>

#include "lucid/config/config.hpp"
#include "lucid/tools/sensitivity.hpp"

namespace lucid::tools {

/// Runs the transparency study on `threads` threads and prints it. Returns 0.
int transparency_study(const SystemConfig& base, int seeds, double goal, unsigned threads);

/// Prints the sensitivity table, the goal (wherever a linear filter exceeds `linear_over` %,
/// every robust model under `robust_under` %) and the RESULT line. `results` holds one result
/// per thesis condition x model, conditions outer. Returns 0.
int sensitivity_report(const SystemConfig& base, const std::vector<SensitivityResult>& results, double linear_over,
                       double robust_under, double score_from_s);

}  // namespace lucid::tools
