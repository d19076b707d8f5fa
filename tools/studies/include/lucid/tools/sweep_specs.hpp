// SPDX-License-Identifier: MIT
#pragma once
// The cases of `lucid sweep`: a grid over config keys (--param KEY=V1,V2,... or
// KEY=START:STOP:N, each case the closed loop controlled and passive), and the thesis's
// estimator study (every condition x every model, open loop). Setup-time code (throws).

#include <string>
#include <utility>
#include <vector>

#include "lucid/config/config.hpp"
#include "lucid/tools/sensitivity.hpp"
#include "lucid/tools/sweep.hpp"

namespace lucid::tools {

/// KEY=V1,V2,... or KEY=START:STOP:N -> the key and its values as text. Throws ConfigError
/// for a malformed spec or a key `schema` does not know (values are checked by param_spec).
[[nodiscard]] std::pair<std::string, std::vector<std::string>> parse_param(const std::string& p,
                                                                           const ConfigSchema& schema);

/// The thesis study: one case per condition x model; metrics rmse_n, rms_f_h_n, percent.
[[nodiscard]] SweepSpec thesis_spec(const SystemConfig& base, double score_from_s);

/// The full grid of `params` over `base` (the first key varies fastest). Every value is
/// applied and validated here, before any case runs.
[[nodiscard]] SweepSpec param_spec(const SystemConfig& base, const std::vector<std::string>& params);

/// The thesis study's rows as sensitivity results, in the order of its cases (conditions outer).
[[nodiscard]] std::vector<SensitivityResult> thesis_results(const SweepSpec& spec, const SweepOutcome& out);

}  // namespace lucid::tools
