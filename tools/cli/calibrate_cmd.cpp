// SPDX-License-Identifier: MIT
// `lucid calibrate` and `lucid estimate`: the attachment-agnostic model's calibration from
// recordings with a load cell, and offline estimation over CSVs and LCM logs.
//   lucid calibrate FILE... -o CAL.toml [--train-fraction F] [--strap]
//       fits the attachment-agnostic model's robot dynamics (effective mass, viscous and
//       Coulomb friction, force offset) from recordings with a load cell, reports the fit,
//       and writes a TOML fragment that `lucid estimate` (and --config) loads.
//   lucid estimate FILE --calibration CAL.toml -o OUT.csv
//       runs the estimator core over a CSV (columns by header name; IC2D names accepted)
//       faster than real time; OUT.csv keeps every input column and adds f_i_est, var_f_i.

#include <CLI/CLI.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <limits>
#include <sstream>

#include <lucid/sensor_sample_t.hpp>
#include <lucid/sim_truth_t.hpp>
#include <map>
#include <memory>

#include "commands.hpp"
#include "lucid/analysis/calibration_fits.hpp"
#include "lucid/common/config.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/common/process.hpp"

#include "lucid/core/seq_tracker.hpp"
#include "lucid/estimator/agnostic_setup.hpp"
#include "lucid/estimator/any_estimator.hpp"
#include "lucid/tools/csv.hpp"
#include "lucid/tools/lcm_log.hpp"

namespace {

namespace agn = lucid::estimator::agnostic;
using lucid::ConfigError;
using lucid::tools::CsvTable;
using lucid::tools::is_lcm_log;

// Column names: lucid's own first, then the IC2D dataset's.
const std::vector<std::string> kTime{"t"};
const std::vector<std::string> kXr{"x_r"};
const std::vector<std::string> kXdR{"xd_r", "v_r"};
const std::vector<std::string> kXddR{"xdd_r", "a_r"};
const std::vector<std::string> kFr{"f_r"};
const std::vector<std::string> kXh{"x_h"};
const std::vector<std::string> kXdH{"xd_h", "v_h"};
const std::vector<std::string> kXddH{"xdd_h", "a_h"};
const std::vector<std::string> kFi{"f_i", "f_int"};

void report_skipped(const CsvTable& t, const std::string& path) {
  if (t.skipped == 0) return;
  std::fprintf(stderr, "lucid: %s: skipped %zu bad rows (%zu of them time outliers), e.g.:\n", path.c_str(), t.skipped,
               t.outliers);
  for (const auto& p : t.problems) std::fprintf(stderr, "  %s\n", p.c_str());
}

using lucid::analysis::fit_robot_dynamics;
using lucid::analysis::fit_strap;
using lucid::analysis::least_squares;
using lucid::analysis::LinearFit;

struct RunResult {
  std::vector<double> f_i_est;
  std::vector<double> var_f_i;
  double dt_s = 0.0;
  std::size_t rejected = 0;
};

// The calibrated attachment-agnostic estimator over a table (no load cell used).
RunResult run_agnostic(const CsvTable& t, const lucid::SystemConfig& c, const std::string& path) {
  const auto& time = t.data[t.require(kTime, path)];
  const auto& xr = t.data[t.require(kXr, path)];
  const auto& fr = t.data[t.require(kFr, path)];
  const int iv = t.find(kXdR), ia = t.find(kXddR), ixh = t.find(kXh), ivh = t.find(kXdH), iah = t.find(kXddH);
  if (c.calibration.strap_enabled) {
    (void)t.require(kXh, path);
    (void)t.require(kXdH, path);
  }
  if (t.rows() < 2) throw ConfigError("estimate: " + path + " has fewer than 2 valid rows");
  std::vector<double> dts;
  dts.reserve(t.rows() - 1);
  for (std::size_t k = 1; k < t.rows(); ++k) dts.push_back(time[k] - time[k - 1]);
  std::nth_element(dts.begin(), dts.begin() + static_cast<std::ptrdiff_t>(dts.size() / 2), dts.end());
  RunResult r;
  r.dt_s = dts[dts.size() / 2];

  agn::Config<double> cfg = lucid::estimator::agnostic_config(c, r.dt_s);
  cfg.initial_force_std_n = 100.0;  // offline: start from a wide prior
  agn::Estimator<double> est(cfg);
  const double nan = std::nan("");
  r.f_i_est.resize(t.rows());
  r.var_f_i.resize(t.rows());
  for (std::size_t k = 0; k < t.rows(); ++k) {
    const auto col = [&](int i) { return i >= 0 ? t.data[static_cast<std::size_t>(i)][k] : nan; };
    agn::Output<double> out{};
    est.step({xr[k], col(iv), col(ia), fr[k], col(ixh), col(ivh), col(iah)}, out);
    r.f_i_est[k] = est.initialised() ? out.f_i : nan;
    r.var_f_i[k] = est.initialised() ? out.var_f_i : nan;
    if (out.rejected) ++r.rejected;
  }
  return r;
}

lucid::SystemConfig load_config(const std::vector<std::string>& files) {
  lucid::SystemConfig c;
  lucid::ConfigSchema schema(c);
  std::ifstream probe(lucid::default_config_path());
  if (probe) schema.apply_file(lucid::default_config_path());
  for (const auto& f : files) schema.apply_file(f);
  if (c.estimator.model == "agnostic") c.controller.signal_source = "sensor";  // offline: no controller
  lucid::validate(c);
  return c;
}

/// The regression pseudo-measurement (agnostic_model.hpp): f_i on every measured signal, fitted
/// on the training rows. Human-side terms only when every file has x_h, xd_h and xdd_h.
void fit_regression(const std::vector<CsvTable>& tables, const std::vector<std::string>& files, double train_fraction,
                    double coulomb_velocity, lucid::CalibrationParams& cal) {
  bool human = true;
  for (const auto& t : tables) human = human && t.find(kXh) >= 0 && t.find(kXdH) >= 0 && t.find(kXddH) >= 0;
  std::vector<int> terms = {agn::kTermFr,  agn::kTermXddR, agn::kTermXdR, agn::kTermCoulomb,
                            agn::kTermOne, agn::kTermP,    agn::kTermP2,  agn::kTermP3};
  if (human) terms.insert(terms.end(), {agn::kTermXdH, agn::kTermXddH, agn::kTermDeflection});
  // Position normalisation over the training rows.
  double sum = 0.0, sum_sq = 0.0;
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  std::size_t rows = 0;
  for (std::size_t fi = 0; fi < tables.size(); ++fi) {
    const auto& x = tables[fi].data[tables[fi].require(kXr, files[fi])];
    const auto n = static_cast<std::size_t>(std::floor(train_fraction * static_cast<double>(tables[fi].rows())));
    for (std::size_t k = 0; k < n; ++k, ++rows) {
      sum += x[k];
      sum_sq += x[k] * x[k];
      lo = std::min(lo, x[k]);
      hi = std::max(hi, x[k]);
    }
  }
  agn::Regression<double> reg{};
  reg.position_mean_m = sum / static_cast<double>(rows);
  reg.position_scale_m = std::max(
      1e-6, std::sqrt(std::max(0.0, sum_sq / static_cast<double>(rows) - reg.position_mean_m * reg.position_mean_m)));
  reg.position_min_m = lo;
  reg.position_max_m = hi;
  reg.coulomb_velocity_m_per_s = coulomb_velocity;
  Eigen::MatrixXd a(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(terms.size()));
  Eigen::VectorXd y(static_cast<Eigen::Index>(rows));
  Eigen::Index row = 0;
  const double nan = std::nan("");
  for (std::size_t fi = 0; fi < tables.size(); ++fi) {
    const auto& t = tables[fi];
    const auto col = [&](const std::vector<std::string>& names, std::size_t k) {
      const int i = t.find(names);
      return i >= 0 ? t.data[static_cast<std::size_t>(i)][k] : nan;
    };
    const auto n = static_cast<std::size_t>(std::floor(train_fraction * static_cast<double>(t.rows())));
    for (std::size_t k = 0; k < n; ++k, ++row) {
      const agn::Sample<double> s{col(kXr, k), col(kXdR, k), col(kXddR, k), col(kFr, k),
                                  col(kXh, k), col(kXdH, k), col(kXddH, k)};
      double phi[agn::kRegressionTerms];
      agn::regression_basis(s, reg, phi);
      for (std::size_t j = 0; j < terms.size(); ++j) a(row, static_cast<Eigen::Index>(j)) = phi[terms[j]];
      y(row) = col(kFi, k);
    }
  }
  const LinearFit fit = least_squares(a, y);
  cal.regression_coefficients.assign(agn::kRegressionTerms, 0.0);
  for (std::size_t j = 0; j < terms.size(); ++j) {
    cal.regression_coefficients[static_cast<std::size_t>(terms[j])] = fit.coef(static_cast<Eigen::Index>(j));
  }
  cal.regression_enabled = true;
  cal.regression_replaces_dynamics = true;
  cal.regression_position_mean_m = reg.position_mean_m;
  cal.regression_position_scale_m = reg.position_scale_m;
  cal.regression_position_min_m = reg.position_min_m;
  cal.regression_position_max_m = reg.position_max_m;
  cal.regression_std_n = std::max(fit.residual_rms, 1e-3);
  std::printf("  regression of f_i on %zu terms (robot dynamics, x_r polynomial%s): residual %.3f N, R^2 %.4f\n",
              terms.size(), human ? ", human side, strap" : "; no human-side columns", fit.residual_rms, fit.r_squared);
}

int calibrate(const std::vector<std::string>& files, const std::string& out_path, double train_fraction, bool strap,
              double coulomb_velocity, bool regression) {
  std::vector<CsvTable> tables;
  std::size_t total = 0;
  for (const auto& f : files) {
    tables.push_back(lucid::tools::read_csv(f));
    report_skipped(tables.back(), f);
    for (const auto* names : {&kTime, &kXr, &kXdR, &kXddR, &kFr, &kFi}) (void)tables.back().require(*names, f);
    if (strap) {
      for (const auto* names : {&kXh, &kXdH}) (void)tables.back().require(*names, f);
    }
    total += static_cast<std::size_t>(std::floor(train_fraction * static_cast<double>(tables.back().rows())));
  }
  if (total < 100) throw ConfigError("calibrate: only " + std::to_string(total) + " rows to fit (need at least 100)");
  // Robot dynamics: f_r - f_i = m xdd_r + b xd_r + F_c tanh(xd_r / v_c) + f_0; the strap:
  // f_i = K (x_r - x_h) + c (xd_r - xd_h) + f_0. The training rows of every file, in order.
  const auto rows_total = static_cast<Eigen::Index>(total);
  Eigen::VectorXd xdd_r(rows_total), xd_r(rows_total), f_r(rows_total), f_i(rows_total);
  Eigen::VectorXd deflection(rows_total), deflection_rate(rows_total);
  Eigen::Index row = 0;
  std::printf("lucid calibrate: attachment-agnostic model, first %.0f %% of each file\n", 100 * train_fraction);
  for (std::size_t fi = 0; fi < tables.size(); ++fi) {
    const auto& t = tables[fi];
    const auto n = static_cast<std::size_t>(std::floor(train_fraction * static_cast<double>(t.rows())));
    const auto& v = t.data[t.require(kXdR, files[fi])];
    const auto& acc = t.data[t.require(kXddR, files[fi])];
    const auto& fr = t.data[t.require(kFr, files[fi])];
    const auto& fint = t.data[t.require(kFi, files[fi])];
    const auto& xr = t.data[t.require(kXr, files[fi])];
    const Eigen::Index first = row;
    for (std::size_t k = 0; k < n; ++k, ++row) {
      xdd_r(row) = acc[k];
      xd_r(row) = v[k];
      f_r(row) = fr[k];
      f_i(row) = fint[k];
      if (strap) {
        const auto& xh = t.data[t.require(kXh, files[fi])];
        const auto& vh = t.data[t.require(kXdH, files[fi])];
        deflection(row) = xr[k] - xh[k];
        deflection_rate(row) = v[k] - vh[k];
      }
    }
    const Eigen::Index m = row - first;
    const LinearFit own = fit_robot_dynamics(xdd_r.segment(first, m), xd_r.segment(first, m), f_r.segment(first, m),
                                             f_i.segment(first, m), coulomb_velocity)
                              .fit;
    std::printf("  %-40s %7zu rows: m %7.3f kg  b %8.2f N*s/m  F_c %6.2f N  f_0 %7.2f N  residual %.3f N\n",
                files[fi].c_str(), n, own.coef(0), own.coef(1), own.coef(2), own.coef(3), own.residual_rms);
  }
  const LinearFit fit = fit_robot_dynamics(xdd_r, xd_r, f_r, f_i, coulomb_velocity).fit;
  std::printf("  joint fit over %zu rows: m %.4f kg, b %.3f N*s/m, F_c %.3f N, f_0 %.3f N; residual %.3f N, R^2 %.4f\n",
              fit.samples, fit.coef(0), fit.coef(1), fit.coef(2), fit.coef(3), fit.residual_rms, fit.r_squared);
  if (!(fit.coef(0) > 0.0)) {
    throw ConfigError("calibrate: the fit gave a non-positive mass (" + std::to_string(fit.coef(0)) +
                      " kg): the recording does not excite the robot's dynamics");
  }
  if (tables.size() > 1) {
    std::printf(
        "  note: force offsets usually differ between runs; per-file calibration (one file) fits each run's own\n");
  }

  lucid::SystemConfig c;
  lucid::ConfigSchema schema(c);
  c.estimator.model = "agnostic";
  auto& cal = c.calibration;
  cal.effective_mass_kg = fit.coef(0);
  cal.viscous_n_s_per_m = fit.coef(1);
  cal.coulomb_n = fit.coef(2);
  cal.force_offset_n = fit.coef(3);
  cal.coulomb_velocity_m_per_s = coulomb_velocity;
  cal.acceleration_std_m_per_s2 = fit.residual_rms / fit.coef(0);
  cal.fit_residual_rms_n = fit.residual_rms;
  cal.fit_samples = static_cast<int64_t>(fit.samples);
  cal.force_jerk_std = 1e4;
  cal.strap_enabled = strap;
  if (strap) {
    const LinearFit s = fit_strap(deflection, deflection_rate, f_i).fit;
    cal.strap_stiffness_n_per_m = s.coef(0);
    cal.strap_damping_n_s_per_m = s.coef(1);
    cal.strap_offset_n = s.coef(2);
    cal.strap_std_n = std::max(s.residual_rms, 1e-3);
    std::printf("  strap fit: K %.1f N/m, c %.2f N*s/m, offset %.2f N; residual %.3f N, R^2 %.4f\n", s.coef(0),
                s.coef(1), s.coef(2), s.residual_rms, s.r_squared);
  }
  if (regression) fit_regression(tables, files, train_fraction, coulomb_velocity, cal);
  // The robot-side signals may lag the load cell (filters, transport): fit the lead that
  // predicts the estimate ahead, on the training rows only.
  {
    lucid::SystemConfig trial = c;
    trial.controller.signal_source = "sensor";
    double best_sse = std::numeric_limits<double>::infinity();
    double best_lead = 0.0;
    std::printf("  output lead (robot signals behind the force), RMSE on the training rows:");
    for (int step = 0; step <= 10; ++step) {
      double sse = 0.0;
      std::size_t count = 0;
      double dt = 0.0;
      for (std::size_t fi = 0; fi < tables.size(); ++fi) {
        const auto& t = tables[fi];
        const auto& time = t.data[t.require(kTime, files[fi])];
        dt = (time.back() - time.front()) / static_cast<double>(t.rows() - 1);
        trial.calibration.output_lead_s = step * dt;
        const RunResult r = run_agnostic(t, trial, files[fi]);
        const auto& fint = t.data[t.require(kFi, files[fi])];
        const auto n = static_cast<std::size_t>(std::floor(train_fraction * static_cast<double>(t.rows())));
        for (std::size_t k = n / 10; k < n; ++k) {  // skip the first 10 %: convergence
          if (!std::isfinite(r.f_i_est[k])) continue;
          sse += (r.f_i_est[k] - fint[k]) * (r.f_i_est[k] - fint[k]);
          ++count;
        }
      }
      const double rmse = std::sqrt(sse / static_cast<double>(std::max<std::size_t>(count, 1)));
      std::printf(" %d:%.3f", step, rmse);
      if (sse < best_sse) {
        best_sse = sse;
        best_lead = step * dt;
      }
    }
    cal.output_lead_s = best_lead;
    std::printf("\n  chosen output lead %.4f s\n", best_lead);
  }
  std::ostringstream out;
  const std::time_t now = std::time(nullptr);
  char date[32];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M:%S", std::gmtime(&now));
  out << "# lucid calibration, written by `lucid calibrate` at " << date << " UTC\n# from:";
  for (const auto& f : files) out << " " << f;
  out << "\n# train fraction " << train_fraction << "; load with `lucid estimate --calibration` or --config\n\n";
  out << "[estimator]\nmodel = \"agnostic\"\n\n[calibration]\n";
  for (const auto& e : schema.entries()) {
    if (e.key.rfind("calibration.", 0) == 0) out << e.key.substr(12) << " = " << e.show() << "\n";
  }
  lucid::write_text_file(out_path, out.str());
  std::printf("  wrote %s\n", out_path.c_str());
  return 0;
}

/// The configured estimator (any model) over the SENSOR events of an LCM log.
int estimate_log(const std::string& path, const std::vector<std::string>& config_files, const std::string& out_path,
                 const std::string& prefix, bool allow_damaged) {
  const lucid::SystemConfig c = load_config(config_files);
  const auto est = lucid::estimator::make_estimator(c);
  lucid::tools::LogReader log(path);
  lucid::tools::LogEvent ev;
  CsvTable t;
  t.columns = {"t",    "seq",   "x_r", "xd_r",    "xdd_r",   "f_r",     "x_h",
               "xd_h", "xdd_h", "f_i", "f_i_est", "var_f_i", "f_i_true"};
  t.data.assign(t.columns.size(), {});
  std::map<int64_t, double> truth;  // SIM_TRUTH f_i by seq
  std::map<std::string, int64_t> other_channels;
  std::vector<std::string> problems;
  lucid::SeqTracker seqs;
  lucid::estimator::AnyOutput out{};
  int64_t first_utime = 0, previous_seq = 0, undecodable = 0;
  const double nan = std::nan("");
  const auto start = std::chrono::steady_clock::now();
  while (log.next(ev)) {
    const int len = static_cast<int>(ev.data.size());
    if (ev.channel == prefix + "SENSOR") {
      lucid::sensor_sample_t s{};
      if (s.decode(ev.data.data(), 0, len) < 0) {
        if (++undecodable <= 5) {
          problems.push_back("event " + std::to_string(ev.number) + " (byte " + std::to_string(ev.offset) +
                             "): SENSOR does not decode as lucid.sensor_sample_t (type fingerprint or length)");
        }
        continue;
      }
      const auto r = seqs.observe(s.seq);
      if (r == lucid::SeqTracker::Result::kDuplicate || r == lucid::SeqTracker::Result::kOutOfOrder) continue;
      if (t.rows() == 0) first_utime = s.sample_utime;
      const int64_t elapsed = t.rows() == 0 ? 1 : s.seq - previous_seq;
      previous_seq = s.seq;
      est->step({s.x_r, s.xd_r, s.xdd_r, s.f_r, s.x_h, s.xd_h, s.xdd_h, s.f_i, static_cast<uint32_t>(s.valid),
                 static_cast<uint32_t>(s.fresh)},
                elapsed, out);
      const auto valid = [&](int32_t bit, double v) { return (s.valid & bit) ? v : nan; };
      const double row[] = {static_cast<double>(s.sample_utime - first_utime) * 1e-6,
                            static_cast<double>(s.seq),
                            valid(lucid::sensor_sample_t::X_R, s.x_r),
                            valid(lucid::sensor_sample_t::XD_R, s.xd_r),
                            valid(lucid::sensor_sample_t::XDD_R, s.xdd_r),
                            valid(lucid::sensor_sample_t::F_R, s.f_r),
                            valid(lucid::sensor_sample_t::X_H, s.x_h),
                            valid(lucid::sensor_sample_t::XD_H, s.xd_h),
                            valid(lucid::sensor_sample_t::XDD_H, s.xdd_h),
                            valid(lucid::sensor_sample_t::F_I, s.f_i),
                            out.f_i,
                            out.var_f_i,
                            nan};
      for (std::size_t i = 0; i < t.columns.size(); ++i) t.data[i].push_back(row[i]);
      t.lines.push_back(static_cast<std::size_t>(ev.number));
    } else if (ev.channel == prefix + "SIM_TRUTH") {
      lucid::sim_truth_t tr{};
      if (tr.decode(ev.data.data(), 0, len) >= 0) truth[tr.seq] = tr.f_i;
    } else {
      ++other_channels[ev.channel];
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (t.rows() == 0) {
    throw ConfigError("estimate: " + path + " has no decodable " + prefix + "SENSOR events (" +
                      std::to_string(log.events()) + " events read)");
  }
  auto& truth_col = t.data.back();
  for (std::size_t k = 0; k < t.rows(); ++k) {
    const auto it = truth.find(static_cast<int64_t>(t.data[1][k]));
    if (it != truth.end()) truth_col[k] = it->second;
  }
  lucid::tools::write_csv(out_path, t);
  for (const auto& p : log.problems()) std::fprintf(stderr, "lucid estimate: %s: %s\n", path.c_str(), p.c_str());
  for (const auto& p : problems) std::fprintf(stderr, "lucid estimate: %s: %s\n", path.c_str(), p.c_str());
  if (undecodable > 5)
    std::fprintf(stderr, "lucid estimate: %lld undecodable SENSOR events in all\n",
                 static_cast<long long>(undecodable));
  std::string others;
  for (const auto& [ch, n] : other_channels) others += " " + ch + "(" + std::to_string(n) + ")";
  std::printf(
      "lucid estimate: %s: %zu samples (%lld lost, %lld duplicates), model %s, %.0f samples/s; other "
      "channels:%s; wrote %s\n",
      path.c_str(), t.rows(), static_cast<long long>(seqs.lost()), static_cast<long long>(seqs.duplicates()),
      c.estimator.model.c_str(), static_cast<double>(t.rows()) / std::max(seconds, 1e-9),
      others.empty() ? " none" : others.c_str(), out_path.c_str());
  return lucid::tools::check_damage("lucid estimate", path, log.damage(), allow_damaged);
}

int estimate(const std::string& path, const std::vector<std::string>& calibration_files, const std::string& out_path,
             const std::string& prefix, bool allow_damaged) {
  if (is_lcm_log(path)) return estimate_log(path, calibration_files, out_path, prefix, allow_damaged);
  const lucid::SystemConfig c = load_config(calibration_files);
  if (c.estimator.model != "agnostic") {
    throw ConfigError("estimate: estimator.model = \"" + c.estimator.model +
                      "\": offline estimation runs the calibrated \"agnostic\" model (write one with lucid calibrate)");
  }
  CsvTable t = lucid::tools::read_csv(path);
  report_skipped(t, path);
  const auto start = std::chrono::steady_clock::now();
  RunResult r = run_agnostic(t, c, path);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  t.columns.emplace_back("f_i_est");
  t.data.push_back(std::move(r.f_i_est));
  t.columns.emplace_back("var_f_i");
  t.data.push_back(std::move(r.var_f_i));
  lucid::tools::write_csv(out_path, t);
  std::printf(
      "lucid estimate: %zu rows (dt %.6g s), %zu with rejected values, %.0f rows/s (%.0fx real time); wrote %s\n",
      t.rows(), r.dt_s, r.rejected, static_cast<double>(t.rows()) / seconds,
      static_cast<double>(t.rows()) * r.dt_s / seconds, out_path.c_str());
  return 0;
}

}  // namespace

namespace lucid::tools {

Subcommand add_calibrate_command(CLI::App& parent) {
  struct Args {
    std::vector<std::string> files;
    std::string out;
    double fraction = 1.0;
    double coulomb_velocity = 0.01;
    bool strap = false;
    bool no_regression = false;
  };
  auto a = std::make_shared<Args>();
  auto* cal = parent.add_subcommand("calibrate", "fit the robot dynamics from recordings with a load cell (f_i/f_int)");
  cal->add_option("files", a->files, "CSV recordings (t, x_r, xd_r|v_r, xdd_r|a_r, f_r, f_i|f_int)")
      ->required()
      ->check(CLI::ExistingFile);
  cal->add_option("-o,--output", a->out, "calibration TOML to write")->required();
  cal->add_option("--train-fraction", a->fraction, "fit on the first fraction of each file's rows")
      ->check(CLI::Range(0.01, 1.0))
      ->capture_default_str();
  cal->add_option("--coulomb-velocity", a->coulomb_velocity, "v_c of tanh(xd_r / v_c) [m/s]")
      ->check(CLI::Range(1e-5, 1.0))
      ->capture_default_str();
  cal->add_flag("--strap", a->strap,
                "also fit a linear strap (needs x_h, xd_h|v_h) and use it as a pseudo-measurement");
  cal->add_flag("--no-regression", a->no_regression,
                "do not fit the regression of f_i on every measured signal (robot dynamics only)");
  return {cal,
          [a] { return calibrate(a->files, a->out, a->fraction, a->strap, a->coulomb_velocity, !a->no_regression); }};
}

Subcommand add_estimate_command(CLI::App& parent) {
  struct Args {
    std::string file, out, prefix;
    std::vector<std::string> calibration;
    bool allow_damaged = false;
  };
  auto a = std::make_shared<Args>();
  auto* est = parent.add_subcommand("estimate", "run the calibrated estimator over a CSV recording");
  est->add_option("--channel-prefix", a->prefix, "LCM log: the channel prefix of the run");
  est->add_option("file", a->file,
                  "CSV recording (t, x_r, xd_r|v_r, xdd_r|a_r, f_r), or an LCM log (its SENSOR events; any "
                  "estimator.model of the --calibration/config files)")
      ->required()
      ->check(CLI::ExistingFile);
  est->add_option("--calibration", a->calibration,
                  "calibration TOML(s) from lucid calibrate, or config TOML(s) for a log (regular files)")
      ->required();
  est->add_option("-o,--output", a->out, "CSV to write (inputs + f_i_est, var_f_i)")->required();
  est->add_flag("--allow-damaged", a->allow_damaged, "LCM log: " + allow_damaged_help());
  return {est, [a] { return estimate(a->file, a->calibration, a->out, a->prefix, a->allow_damaged); }};
}

}  // namespace lucid::tools
