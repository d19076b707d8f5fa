// SPDX-License-Identifier: MIT
#include "lucid/tools/sweep_specs.hpp"

#include <algorithm>
#include <cstdio>
#include <memory>

#include "lucid/analysis/run_stats.hpp"
#include "lucid/tools/closed_loop.hpp"

namespace lucid::tools {

namespace {

std::string format_value(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

}  // namespace

/// KEY=V1,V2,... or KEY=START:STOP:N -> key and value strings.
std::pair<std::string, std::vector<std::string>> parse_param(const std::string& p, const ConfigSchema& schema) {
  const auto eq = p.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == p.size()) {
    throw ConfigError("sweep: --param '" + p + "': expected KEY=V1,V2,... or KEY=START:STOP:N");
  }
  const std::string key = p.substr(0, eq), spec = p.substr(eq + 1);
  if (schema.find(key) == nullptr) throw ConfigError("sweep: --param '" + p + "': unknown config key '" + key + "'");
  std::vector<std::string> values;
  if (std::count(spec.begin(), spec.end(), ':') == 2) {
    double a = 0, b = 0;
    long n = 0;
    char tail = 0;
    if (std::sscanf(spec.c_str(), "%lf:%lf:%ld%c", &a, &b, &n, &tail) != 3 || n < 2 || n > 10000) {
      throw ConfigError("sweep: --param '" + p + "': START:STOP:N needs numbers and 2 <= N <= 10000");
    }
    for (long i = 0; i < n; ++i)
      values.push_back(format_value(a + (b - a) * static_cast<double>(i) / static_cast<double>(n - 1)));
  } else {
    std::string cur;
    for (const char c : spec + ",") {
      if (c == ',') {
        if (cur.empty()) throw ConfigError("sweep: --param '" + p + "': an empty value");
        values.push_back(cur);
        cur.clear();
      } else {
        cur += c;
      }
    }
  }
  return {key, values};
}

SweepSpec thesis_spec(const SystemConfig& base, double score_from_s) {
  SweepSpec spec;
  spec.label_columns = {"group", "condition", "model", "robust"};
  spec.metric_columns = {"rmse_n", "rms_f_h_n", "percent"};
  const auto conditions = std::make_shared<std::vector<SensitivityCondition>>(thesis_conditions());
  const auto models = std::make_shared<std::vector<SensitivityModel>>(sensitivity_models());
  for (std::size_t c = 0; c < conditions->size(); ++c) {
    for (std::size_t m = 0; m < models->size(); ++m) {
      const auto& cond = (*conditions)[c];
      const auto& model = (*models)[m];
      spec.cases.push_back({cond.name + " / " + model.name,
                            {cond.group, cond.name, model.name, model.robust ? "yes" : "no"},
                            [base, conditions, models, c, m, score_from_s] {
                              const SensitivityResult r =
                                  run_sensitivity(base, (*conditions)[c], (*models)[m], score_from_s);
                              return std::vector<double>{r.rmse_n, r.rms_f_h_n, r.percent};
                            }});
    }
  }
  return spec;
}

SweepSpec param_spec(const SystemConfig& base, const std::vector<std::string>& params) {
  SystemConfig probe = base;
  ConfigSchema probe_schema(probe);
  std::vector<std::pair<std::string, std::vector<std::string>>> axes;
  axes.reserve(params.size());
  for (const auto& p : params) axes.push_back(parse_param(p, probe_schema));
  SweepSpec spec;
  for (const auto& [key, values] : axes) spec.label_columns.push_back(key);
  spec.metric_columns = {"transparency_ratio", "rms_f_i_n", "passive_rms_f_i_n", "estimate_rmse_n",
                         "max_abs_f_i_n",      "saturated", "running_fraction"};
  std::vector<std::size_t> index(axes.size(), 0);
  for (;;) {
    SystemConfig c = base;
    ConfigSchema schema(c);
    std::string id;
    std::vector<std::string> labels;
    for (std::size_t a = 0; a < axes.size(); ++a) {
      const std::string& v = axes[a].second[index[a]];
      schema.apply_value(axes[a].first, v, "--param " + axes[a].first);  // bad values fail here, before any run
      id += (a > 0 ? ";" : "") + axes[a].first + "=" + v;
      labels.push_back(v);
    }
    validate(c);
    spec.cases.push_back({id, labels, [c] {
                            const ClosedLoopMetrics ctl = run_closed_loop(c);
                            SystemConfig passive = c;
                            passive.controller.mode = "disabled";
                            const ClosedLoopMetrics pas = run_closed_loop(passive);
                            return std::vector<double>{
                                analysis::transparency_ratio(ctl.rms_f_i_n, pas.rms_f_i_n),
                                ctl.rms_f_i_n,
                                pas.rms_f_i_n,
                                ctl.estimate_rmse_n,
                                ctl.max_abs_f_i_n,
                                static_cast<double>(ctl.saturated),
                                static_cast<double>(ctl.running_ticks) / static_cast<double>(ctl.ticks)};
                          }});
    std::size_t a = 0;
    while (a < axes.size() && ++index[a] == axes[a].second.size()) index[a++] = 0;
    if (a == axes.size()) break;
  }
  return spec;
}

/// The thesis study's rows as sensitivity results, in the order of its cases (conditions outer).
std::vector<SensitivityResult> thesis_results(const SweepSpec& spec, const SweepOutcome& out) {
  std::vector<SensitivityResult> results;
  for (const auto& c : spec.cases) {
    const auto it = out.rows.find(c.id);
    if (it == out.rows.end()) continue;
    const auto& m = it->second.metrics;
    results.push_back({m[0], m[1], m[2]});
  }
  return results;
}

}  // namespace lucid::tools
