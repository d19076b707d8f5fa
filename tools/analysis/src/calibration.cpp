// SPDX-License-Identifier: MIT
#include "lucid/analysis/calibration.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>
#include <sstream>

#include "lucid/estimator/agnostic_setup.hpp"

namespace lucid::analysis {

namespace {

namespace agn = estimator::agnostic;
namespace col = tools::columns;
using tools::CsvTable;

}  // namespace

const std::vector<std::string>& regression_term_names() {
  static const std::vector<std::string> names = {"f_r", "xdd_r", "xd_r", "coulomb", "one",       "p",
                                                 "p2",  "p3",    "xd_h", "xdd_h",   "deflection"};
  return names;
}

namespace {

[[noreturn]] void refuse_term(const std::string& name, const std::string& why) {
  throw ConfigError("regression term '" + name + "' " + why);
}

std::size_t training_rows(const CsvTable& t, double train_fraction) {
  return static_cast<std::size_t>(std::floor(train_fraction * static_cast<double>(t.rows())));
}

/// Each file's rest period: its first training rows with robot and human at rest.
std::vector<std::size_t> rest_rows(const std::vector<CsvTable>& tables, const std::vector<std::string>& paths,
                                   const CalibrationOptions& o) {
  std::vector<std::size_t> out;
  for (std::size_t fi = 0; fi < tables.size(); ++fi) {
    const auto& t = tables[fi];
    const auto& time = t.data[t.require(col::kTime, paths[fi])];
    const std::size_t n = training_rows(t, o.train_fraction);
    const auto still = [&](const std::vector<std::string>& names, std::size_t k, double tol) {
      const int i = t.find(names);
      return i < 0 || !(std::fabs(t.data[static_cast<std::size_t>(i)][k]) > tol);  // absent or NaN: not checked
    };
    std::size_t k = 0;
    while (k < n && still(col::kXdR, k, o.rest_velocity_tolerance_m_per_s) &&
           still(col::kXdH, k, o.rest_velocity_tolerance_m_per_s) &&
           still(col::kXddR, k, o.rest_acceleration_tolerance_m_per_s2) &&
           still(col::kXddH, k, o.rest_acceleration_tolerance_m_per_s2)) {
      ++k;
    }
    out.push_back(k > 1 && time[k - 1] - time[0] >= o.min_rest_s ? k : 0);
  }
  return out;
}

/// The session offsets (calibration.hpp) of a linear model whose error in f_i is
/// sign (a coef - y), fitted on the rows of all files but one (file_start: each file's first
/// row, and the end). rest[f]: file f's first rows at rest.
void measure_session_offsets(const Eigen::MatrixXd& a, const Eigen::VectorXd& y, double sign,
                             const std::vector<Eigen::Index>& file_start, const std::vector<std::size_t>& rest,
                             SessionOffsets& out) {
  const std::size_t files = file_start.size() - 1;
  out.measured = files >= 2;
  if (!out.measured) return;
  double sq = 0.0, tare_sq = 0.0;
  std::size_t tared = 0;
  for (std::size_t f = 0; f < files; ++f) {
    const Eigen::Index first = file_start[f], n = file_start[f + 1] - first;
    Eigen::MatrixXd train(a.rows() - n, a.cols());
    Eigen::VectorXd y_train(a.rows() - n);
    train << a.topRows(first), a.bottomRows(a.rows() - first - n);
    y_train << y.head(first), y.tail(a.rows() - first - n);
    const Eigen::VectorXd err =
        sign * (a.middleRows(first, n) * least_squares(train, y_train).coef - y.segment(first, n));
    FileSession& s = out.files[f];
    s.offset_n = err.mean();
    sq += s.offset_n * s.offset_n;
    // A tare assumes this session's rest force is the other files' (their mean).
    double others = 0.0;
    std::size_t with_rest = 0;
    for (std::size_t g = 0; g < files; ++g) {
      if (g == f || rest[g] == 0) continue;
      others += out.files[g].rest_force_n;
      ++with_rest;
    }
    if (rest[f] == 0 || with_rest == 0) continue;
    const double rest_error = err.head(static_cast<Eigen::Index>(rest[f])).mean();
    s.tare_offset_n = s.offset_n - rest_error + (others / static_cast<double>(with_rest) - s.rest_force_n);
    tare_sq += s.tare_offset_n * s.tare_offset_n;
    ++tared;
  }
  out.offset_std_n = std::sqrt(sq / static_cast<double>(files));
  out.tare_offset_std_n = tared > 0 ? std::sqrt(tare_sq / static_cast<double>(tared)) : std::nan("");
  out.tared = tared;
}

/// The regression pseudo-measurement (agnostic_model.hpp): f_i on the measured signals, fitted
/// on the training rows. Human-side terms only when every file has x_h, xd_h and xdd_h.
RegressionFit fit_regression(const std::vector<CsvTable>& tables, const std::vector<std::string>& paths,
                             const CalibrationOptions& o, const std::vector<std::size_t>& rest,
                             SessionOffsets& sessions, CalibrationParams& cal) {
  bool human = true;
  for (const auto& t : tables)
    human = human && t.find(col::kXh) >= 0 && t.find(col::kXdH) >= 0 && t.find(col::kXddH) >= 0;
  std::vector<int> terms;
  const auto& term_names = regression_term_names();
  if (o.regression_terms.empty()) {
    // The default carries over to another session: no absolute position (the encoders' zeros
    // and the strap's rest deflection move between sessions; README, "What carries over").
    terms = {agn::kTermFr, agn::kTermXddR, agn::kTermXdR, agn::kTermCoulomb, agn::kTermOne};
    if (human) terms.insert(terms.end(), {agn::kTermXdH, agn::kTermXddH});
  } else {
    for (const std::string& name : o.regression_terms) {
      const auto it = std::find(term_names.begin(), term_names.end(), name);
      if (it == term_names.end()) {
        std::string allowed;
        for (const auto& n : term_names) {
          if (!allowed.empty()) allowed += ", ";
          allowed += n;
        }
        refuse_term(name, "is not one of: " + allowed);
      }
      const auto term = static_cast<int>(it - term_names.begin());
      const bool needs_human = term == agn::kTermXdH || term == agn::kTermXddH || term == agn::kTermDeflection;
      if (needs_human && !human) {
        refuse_term(name, "needs x_h, xd_h and xdd_h in every recording");
      }
      if (std::find(terms.begin(), terms.end(), term) != terms.end()) {
        refuse_term(name, "is listed twice");
      }
      terms.push_back(term);
    }
    human = std::any_of(terms.begin(), terms.end(),
                        [](int t) { return t == agn::kTermXdH || t == agn::kTermXddH || t == agn::kTermDeflection; });
  }
  // Position normalisation over the training rows.
  double sum = 0.0, sum_sq = 0.0;
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  std::size_t rows = 0;
  for (std::size_t fi = 0; fi < tables.size(); ++fi) {
    const auto& x = tables[fi].data[tables[fi].require(col::kXr, paths[fi])];
    const std::size_t n = training_rows(tables[fi], o.train_fraction);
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
  reg.coulomb_velocity_m_per_s = o.coulomb_velocity_m_per_s;
  Eigen::MatrixXd a(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(terms.size()));
  Eigen::VectorXd y(static_cast<Eigen::Index>(rows));
  Eigen::Index row = 0;
  const double nan = std::nan("");
  for (const auto& t : tables) {
    const auto value = [&](const std::vector<std::string>& names, std::size_t k) {
      const int i = t.find(names);
      return i >= 0 ? t.data[static_cast<std::size_t>(i)][k] : nan;
    };
    const std::size_t n = training_rows(t, o.train_fraction);
    for (std::size_t k = 0; k < n; ++k, ++row) {
      const agn::Sample<double> s{value(col::kXr, k), value(col::kXdR, k), value(col::kXddR, k), value(col::kFr, k),
                                  value(col::kXh, k), value(col::kXdH, k), value(col::kXddH, k)};
      double phi[agn::kRegressionTerms];
      agn::regression_basis(s, reg, phi);
      for (std::size_t j = 0; j < terms.size(); ++j) a(row, static_cast<Eigen::Index>(j)) = phi[terms[j]];
      y(row) = value(col::kFi, k);
    }
  }
  RegressionFit out;
  out.terms = terms.size();
  out.human_side = human;
  out.fit = least_squares(a, y);
  // Which terms carry over: each dropped in turn, within the rows and leave one file out.
  std::vector<Eigen::Index> file_start;
  Eigen::Index start = 0;
  for (const auto& t : tables) {
    file_start.push_back(start);
    start += static_cast<Eigen::Index>(training_rows(t, o.train_fraction));
  }
  file_start.push_back(start);
  measure_session_offsets(a, y, 1.0, file_start, rest, sessions);
  const auto without = [&](const Eigen::MatrixXd& m, Eigen::Index col) {
    Eigen::MatrixXd r(m.rows(), m.cols() - 1);
    for (Eigen::Index c = 0, k = 0; c < m.cols(); ++c) {
      if (c != col) r.col(k++) = m.col(c);
    }
    return r;
  };
  const auto across_files = [&](const Eigen::MatrixXd& m) {
    if (tables.size() < 2) return nan;
    double squares = 0.0;
    for (std::size_t f = 0; f < tables.size(); ++f) {
      const Eigen::Index first = file_start[f], n = file_start[f + 1] - first;
      Eigen::MatrixXd train(m.rows() - n, m.cols());
      Eigen::VectorXd y_train(m.rows() - n);
      train << m.topRows(first), m.bottomRows(m.rows() - first - n);
      y_train << y.head(first), y.tail(m.rows() - first - n);
      const LinearFit fit = least_squares(train, y_train);
      squares += (m.middleRows(first, n) * fit.coef - y.segment(first, n)).squaredNorm();
    }
    return std::sqrt(squares / static_cast<double>(m.rows()));
  };
  out.across_files_rmse_n = across_files(a);
  for (std::size_t j = 0; j < terms.size() && terms.size() > 1; ++j) {
    const Eigen::MatrixXd reduced = without(a, static_cast<Eigen::Index>(j));
    TermContribution c;
    c.name = term_names[static_cast<std::size_t>(terms[j])];
    c.in_sample_n = least_squares(reduced, y).residual_rms - out.fit.residual_rms;
    c.across_files_n = across_files(reduced) - out.across_files_rmse_n;
    out.contributions.push_back(c);
  }
  cal.regression_coefficients.assign(agn::kRegressionTerms, 0.0);
  for (std::size_t j = 0; j < terms.size(); ++j) {
    cal.regression_coefficients[static_cast<std::size_t>(terms[j])] = out.fit.coef(static_cast<Eigen::Index>(j));
  }
  cal.regression_enabled = true;
  cal.regression_replaces_dynamics = true;
  cal.regression_position_mean_m = reg.position_mean_m;
  cal.regression_position_scale_m = reg.position_scale_m;
  cal.regression_position_min_m = reg.position_min_m;
  cal.regression_position_max_m = reg.position_max_m;
  cal.regression_std_n = std::max(out.fit.residual_rms, 1e-3);
  return out;
}

/// The robot-side signals may lag the load cell (filters, transport): the lead that predicts
/// the estimate best, on the training rows only (their first 10 % skipped: convergence).
void fit_output_lead(const std::vector<CsvTable>& tables, const std::vector<std::string>& paths,
                     const CalibrationOptions& o, SystemConfig trial, Calibration& out) {
  trial.controller.signal_source = "sensor";
  double best_sse = std::numeric_limits<double>::infinity();
  double best_lead = 0.0;
  for (int step = 0; step <= o.lead_steps; ++step) {
    double sse = 0.0;
    std::size_t count = 0;
    double dt = 0.0;
    for (std::size_t fi = 0; fi < tables.size(); ++fi) {
      const auto& t = tables[fi];
      const auto& time = t.data[t.require(col::kTime, paths[fi])];
      dt = (time.back() - time.front()) / static_cast<double>(t.rows() - 1);
      trial.calibration.output_lead_s = step * dt;
      const AgnosticRun r = run_agnostic(t, trial, paths[fi]);
      const auto& fint = t.data[t.require(col::kFi, paths[fi])];
      const std::size_t n = training_rows(t, o.train_fraction);
      for (std::size_t k = n / 10; k < n; ++k) {
        if (!std::isfinite(r.f_i_est[k])) continue;
        sse += (r.f_i_est[k] - fint[k]) * (r.f_i_est[k] - fint[k]);
        ++count;
      }
    }
    out.lead_rmse_n.push_back(std::sqrt(sse / static_cast<double>(std::max<std::size_t>(count, 1))));
    out.lead_step_s = dt;
    if (sse < best_sse) {
      best_sse = sse;
      best_lead = step * dt;
    }
  }
  out.params.output_lead_s = best_lead;
}

/// How much the filter's own variance of f_i understates its error on the training rows (their
/// first 10 % skipped), each file's mean error taken off (the offset between sessions has its
/// own term): the filter treats the regression's residual as white, and it is not. The filter
/// runs with the lead chosen, without offset tracking and without the session offset's variance.
void measure_variance_scale(const std::vector<CsvTable>& tables, const std::vector<std::string>& paths,
                            const CalibrationOptions& o, SystemConfig trial, Calibration& out) {
  trial.calibration.output_lead_s = out.params.output_lead_s;
  trial.calibration.offset_tracking = false;
  trial.calibration.session_offset_std_n = 0.0;
  trial.calibration.force_variance_scale = 1.0;
  double error_sq = 0.0, variance = 0.0;
  for (std::size_t fi = 0; fi < tables.size(); ++fi) {
    const auto& t = tables[fi];
    const AgnosticRun r = run_agnostic(t, trial, paths[fi]);
    const auto& fint = t.data[t.require(col::kFi, paths[fi])];
    const std::size_t n = training_rows(t, o.train_fraction);
    double sum = 0.0, sum_sq = 0.0, var = 0.0;
    std::size_t count = 0;
    for (std::size_t k = n / 10; k < n; ++k) {
      const double e = r.f_i_est[k] - fint[k];
      if (!std::isfinite(e) || !std::isfinite(r.var_f_i[k])) continue;
      sum += e;
      sum_sq += e * e;
      var += r.var_f_i[k];
      ++count;
    }
    if (count < 2) continue;
    error_sq += sum_sq - sum * sum / static_cast<double>(count);
    variance += var;
  }
  out.variance_scale_measured = variance > 0.0;
  if (out.variance_scale_measured) {
    out.params.force_variance_scale = std::clamp(error_sq / variance, 1e-3, 1e3);  // the parameter's range
  }
}

}  // namespace

AgnosticRun run_agnostic(const CsvTable& t, const SystemConfig& c, const std::string& path, double tare_s) {
  const auto& time = t.data[t.require(col::kTime, path)];
  const auto& xr = t.data[t.require(col::kXr, path)];
  const auto& fr = t.data[t.require(col::kFr, path)];
  const int iv = t.find(col::kXdR), ia = t.find(col::kXddR), ixh = t.find(col::kXh), ivh = t.find(col::kXdH),
            iah = t.find(col::kXddH);
  if (c.calibration.strap_enabled) {
    (void)t.require(col::kXh, path);
    (void)t.require(col::kXdH, path);
  }
  if (t.rows() < 2) throw ConfigError("estimate: " + path + " has fewer than 2 valid rows");
  std::vector<double> dts;
  dts.reserve(t.rows() - 1);
  for (std::size_t k = 1; k < t.rows(); ++k) dts.push_back(time[k] - time[k - 1]);
  std::nth_element(dts.begin(), dts.begin() + static_cast<std::ptrdiff_t>(dts.size() / 2), dts.end());
  AgnosticRun r;
  r.dt_s = dts[dts.size() / 2];

  agn::Config<double> cfg = estimator::agnostic_config(c, r.dt_s);
  cfg.initial_force_std_n = 100.0;  // offline: start from a wide prior
  agn::Estimator<double> est(cfg);
  const double nan = std::nan("");
  const auto num = [](double v) {
    std::ostringstream o;
    o << v;
    return o.str();
  };
  if (tare_s > 0.0) {
    if (!(tare_s <= time.back() - time.front())) {
      throw ConfigError("estimate --tare " + num(tare_s) + ": " + path + " lasts only " +
                        num(time.back() - time.front()) + " s");
    }
    if (iv < 0) {
      throw ConfigError("estimate --tare: " + path + " has no xd_r (or v_r) column: rest cannot be checked");
    }
    const auto samples = static_cast<int64_t>(std::ceil(tare_s / r.dt_s));
    if (est.begin_tare(samples) == agn::TareStatus::kNoReference) {
      throw ConfigError(
          "estimate --tare: the calibration has no rest period to tare against (calibration.rest_s = "
          "0: none of its files starts with robot and human at rest)");
    }
  }
  r.f_i_est.resize(t.rows());
  r.var_f_i.resize(t.rows());
  for (std::size_t k = 0; k < t.rows(); ++k) {
    const auto value = [&](int i) { return i >= 0 ? t.data[static_cast<std::size_t>(i)][k] : nan; };
    agn::Output<double> out{};
    const bool running = est.tare().status == agn::TareStatus::kRunning;
    est.step({xr[k], value(iv), value(ia), fr[k], value(ixh), value(ivh), value(iah)}, out);
    if (running && est.tare().status != agn::TareStatus::kRunning) r.tare_end_row = k;
    r.f_i_est[k] = est.initialised() ? out.f_i : nan;
    r.var_f_i[k] = est.initialised() ? out.var_f_i : nan;
    if (out.rejected) ++r.rejected;
  }
  r.tare = est.tare().status;
  r.tare_correction_n = est.tare().correction_n;
  r.tracked_offset_n = est.tracked_offset_n();
  r.tracked_weight_s = est.offset().weight_s;
  if (tare_s > 0.0) {
    const std::string at = path + " at t = " + num(time[r.tare_end_row]) + " s";
    switch (r.tare) {
      case agn::TareStatus::kMoved:
        throw ConfigError("estimate --tare: the robot or human moved during the tare (" + at +
                          ": |xd_r|, |xd_h| above estimator.tare_velocity_tolerance_m_per_s = " +
                          num(c.estimator.tare_velocity_tolerance_m_per_s) +
                          " or |xdd_r|, |xdd_h| above estimator.tare_acceleration_tolerance_m_per_s2 = " +
                          num(c.estimator.tare_acceleration_tolerance_m_per_s2) +
                          "): give a shorter --tare, within the rest at the start");
      case agn::TareStatus::kImplausible:
        throw ConfigError(
            "estimate --tare: the correction at the end of the tare (" + at + "), " + num(est.tare().attempted_n) +
            " N, exceeds estimator.tare_max_correction_n = " + num(c.estimator.tare_max_correction_n) + " N: refused");
      case agn::TareStatus::kDone:
        break;
      default:
        throw ConfigError("estimate --tare: " + path + " ended before the tare did: " +
                          std::to_string(est.tare().counted) + " of " + std::to_string(est.tare().samples) +
                          " rest samples counted (rows without a finite xd_r, or before the filter started, "
                          "do not count)");
    }
  }
  return r;
}

Calibration calibrate_agnostic(const std::vector<CsvTable>& tables, const std::vector<std::string>& paths,
                               const CalibrationOptions& o) {
  if (tables.size() != paths.size()) throw ConfigError("calibrate: one path per table");
  std::size_t total = 0;
  for (std::size_t fi = 0; fi < tables.size(); ++fi) {
    for (const auto* names : {&col::kTime, &col::kXr, &col::kXdR, &col::kXddR, &col::kFr, &col::kFi}) {
      (void)tables[fi].require(*names, paths[fi]);
    }
    if (o.strap) {
      for (const auto* names : {&col::kXh, &col::kXdH}) (void)tables[fi].require(*names, paths[fi]);
    }
    if (tables[fi].rows() < 2) {
      throw ConfigError("calibrate: " + paths[fi] + " has " + std::to_string(tables[fi].rows()) +
                        " valid rows (allowed: at least 2 in every file)");
    }
    total += training_rows(tables[fi], o.train_fraction);
  }
  if (total < 100) throw ConfigError("calibrate: only " + std::to_string(total) + " rows to fit (need at least 100)");
  // Robot dynamics: f_r - f_i = m xdd_r + b xd_r + F_c tanh(xd_r / v_c) + f_0; the strap:
  // f_i = K (x_r - x_h) + c (xd_r - xd_h) + f_0. The training rows of every file, in order.
  const auto rows_total = static_cast<Eigen::Index>(total);
  Eigen::VectorXd xdd_r(rows_total), xd_r(rows_total), f_r(rows_total), f_i(rows_total);
  Eigen::VectorXd deflection(rows_total), deflection_rate(rows_total);
  Eigen::Index row = 0;
  Calibration out;
  for (std::size_t fi = 0; fi < tables.size(); ++fi) {
    const auto& t = tables[fi];
    const std::size_t n = training_rows(t, o.train_fraction);
    const auto& v = t.data[t.require(col::kXdR, paths[fi])];
    const auto& acc = t.data[t.require(col::kXddR, paths[fi])];
    const auto& fr = t.data[t.require(col::kFr, paths[fi])];
    const auto& fint = t.data[t.require(col::kFi, paths[fi])];
    const auto& xr = t.data[t.require(col::kXr, paths[fi])];
    const Eigen::Index first = row;
    for (std::size_t k = 0; k < n; ++k, ++row) {
      xdd_r(row) = acc[k];
      xd_r(row) = v[k];
      f_r(row) = fr[k];
      f_i(row) = fint[k];
      if (o.strap) {
        const auto& xh = t.data[t.require(col::kXh, paths[fi])];
        const auto& vh = t.data[t.require(col::kXdH, paths[fi])];
        deflection(row) = xr[k] - xh[k];
        deflection_rate(row) = v[k] - vh[k];
      }
    }
    const Eigen::Index m = row - first;
    out.files.push_back({paths[fi], n,
                         fit_robot_dynamics(xdd_r.segment(first, m), xd_r.segment(first, m), f_r.segment(first, m),
                                            f_i.segment(first, m), o.coulomb_velocity_m_per_s)
                             .fit});
  }
  out.joint = fit_robot_dynamics(xdd_r, xd_r, f_r, f_i, o.coulomb_velocity_m_per_s).fit;
  if (o.on_dynamics_fit) o.on_dynamics_fit(out.files, out.joint);
  const LinearFit& fit = out.joint;
  if (!(fit.coef(0) > 0.0)) {
    throw ConfigError("calibrate: the fit gave a non-positive mass (" + std::to_string(fit.coef(0)) +
                      " kg): the recording does not excite the robot's dynamics");
  }
  SystemConfig c;
  c.estimator.model = "agnostic";
  auto& cal = c.calibration;
  cal.effective_mass_kg = fit.coef(0);
  cal.viscous_n_s_per_m = fit.coef(1);
  cal.coulomb_n = fit.coef(2);
  cal.force_offset_n = fit.coef(3);
  cal.coulomb_velocity_m_per_s = o.coulomb_velocity_m_per_s;
  cal.acceleration_std_m_per_s2 = fit.residual_rms / fit.coef(0);
  cal.fit_residual_rms_n = fit.residual_rms;
  cal.fit_samples = static_cast<int64_t>(fit.samples);
  cal.force_jerk_std = 1e4;
  cal.strap_enabled = o.strap;
  if (o.strap) {
    const LinearFit s = fit_strap(deflection, deflection_rate, f_i).fit;
    cal.strap_stiffness_n_per_m = s.coef(0);
    cal.strap_damping_n_s_per_m = s.coef(1);
    cal.strap_offset_n = s.coef(2);
    cal.strap_std_n = std::max(s.residual_rms, 1e-3);
    out.strap = s;
  }
  // The session offsets and the tare's reference: each file's rest period.
  const std::vector<std::size_t> rest = rest_rows(tables, paths, o);
  double rest_sum = 0.0;
  std::size_t with_rest = 0;
  for (std::size_t fi = 0; fi < tables.size(); ++fi) {
    FileSession fs;
    fs.path = paths[fi];
    if (rest[fi] > 0) {
      const auto& t = tables[fi];
      const auto& time = t.data[t.require(col::kTime, paths[fi])];
      const auto& fint = t.data[t.require(col::kFi, paths[fi])];
      fs.rest_s = time[rest[fi] - 1] - time[0];
      double sum = 0.0;
      for (std::size_t k = 0; k < rest[fi]; ++k) sum += fint[k];
      fs.rest_force_n = sum / static_cast<double>(rest[fi]);
      rest_sum += fs.rest_force_n;
      ++with_rest;
      cal.rest_s += fs.rest_s;
    }
    out.sessions.files.push_back(fs);
  }
  cal.rest_force_n = with_rest > 0 ? rest_sum / static_cast<double>(with_rest) : 0.0;
  // What offset tracking pulls the long-run estimate towards, and what a second of it says:
  // the mean and variance of f_i over every training row, and each file's integral time scale
  // (its own mean removed; a file's sampling period from its time span).
  cal.offset_tracking = o.offset_tracking;
  cal.interaction_mean_n = f_i.mean();
  out.interaction_std_n = std::sqrt((f_i.array() - cal.interaction_mean_n).square().mean());
  double scale_sum = 0.0;
  std::vector<Eigen::VectorXd> series;
  std::vector<double> periods;
  {
    Eigen::Index first = 0;
    for (std::size_t fi = 0; fi < tables.size(); ++fi) {
      const auto m = static_cast<Eigen::Index>(out.files[fi].rows);
      const auto& time = tables[fi].data[tables[fi].require(col::kTime, paths[fi])];
      const double dt = m > 1 ? (time[static_cast<std::size_t>(m - 1)] - time[0]) / static_cast<double>(m - 1) : 0.0;
      scale_sum += static_cast<double>(m) * integral_time_scale_s(f_i.segment(first, m), dt, o.max_correlation_lag_s);
      series.emplace_back(f_i.segment(first, m));
      periods.push_back(dt);
      first += m;
    }
  }
  out.interaction_time_scale_s = scale_sum / static_cast<double>(rows_total);
  // What W seconds of estimate say about the offset: the variance of a W-second mean of f_i,
  // from batch means (BlockVariance). Without two block lengths to fit, the white-noise
  // approximation 2 T_int var(f_i) / W (which, summing the autocorrelation only to its first
  // zero, overstates the variance of long means of a force that swings back and forth).
  out.interaction_blocks =
      fit_block_variance(series, periods, cal.interaction_mean_n, o.interaction_block_lengths_s, o.min_blocks);
  double noise = 2.0 * out.interaction_time_scale_s * out.interaction_std_n * out.interaction_std_n;
  double noise2 = 0.0;
  if (out.interaction_blocks.fitted) {
    noise = std::max(out.interaction_blocks.white_n2_s, 1e-6);  // the range's floor: a negligible white term
    noise2 = out.interaction_blocks.bounded_n2_s2;
  }
  out.offset_trackable = out.interaction_blocks.fitted ? noise + noise2 > 1e-6 : noise > 1e-6;
  if (out.offset_trackable) {
    cal.interaction_noise_n2_s = noise;
    cal.interaction_noise_n2_s2 = noise2;
  } else {
    cal.offset_tracking = false;  // a constant f_i: nothing to tell an offset from
  }
  if (o.regression) {
    out.regression = fit_regression(tables, paths, o, rest, out.sessions, cal);
  } else {
    Eigen::MatrixXd a(rows_total, 4);
    for (Eigen::Index k = 0; k < rows_total; ++k) {
      a.row(k) << xdd_r(k), xd_r(k), estimator::portable_tanh(xd_r(k) / o.coulomb_velocity_m_per_s), 1.0;
    }
    std::vector<Eigen::Index> file_start{0};
    for (const auto& f : out.files) file_start.push_back(file_start.back() + static_cast<Eigen::Index>(f.rows));
    measure_session_offsets(a, f_r - f_i, -1.0, file_start, rest, out.sessions);
  }
  if (out.sessions.measured) {
    cal.session_offset_std_n = out.sessions.offset_std_n;
    cal.session_offset_dof = static_cast<double>(out.sessions.files.size());
    if (std::isfinite(out.sessions.tare_offset_std_n)) {
      cal.tare_offset_std_n = out.sessions.tare_offset_std_n;
      cal.tare_offset_dof = static_cast<double>(out.sessions.tared);
    }
  }
  out.params = cal;
  fit_output_lead(tables, paths, o, c, out);
  measure_variance_scale(tables, paths, o, c, out);
  return out;
}

namespace {
/// printf onto the end of a string (the report's lines; a long path is not cut).
__attribute__((format(printf, 2, 3))) void append(std::string& out, const char* format, ...) {
  va_list args;
  va_start(args, format);
  va_list again;
  va_copy(again, args);
  const int n = std::vsnprintf(nullptr, 0, format, args);
  va_end(args);
  if (n > 0) {
    const std::size_t at = out.size();
    out.resize(at + static_cast<std::size_t>(n) + 1);
    (void)std::vsnprintf(&out[at], static_cast<std::size_t>(n) + 1, format, again);
    out.resize(at + static_cast<std::size_t>(n));
  }
  va_end(again);
}
}  // namespace

SessionReport session_report(const Calibration& cal) {
  SessionReport r;
  std::string& t = r.text;
  const auto& ss = cal.sessions;
  const auto& p = cal.params;
  append(t, "  sessions (the force offset between them is not observable from the robot's signals):\n");
  for (const auto& f : ss.files) {
    if (f.rest_s > 0.0) {
      append(t, "    %-40s rest %5.2f s at %7.2f N", f.path.c_str(), f.rest_s, f.rest_force_n);
    } else {
      append(t, "    %-40s no rest at the start      ", f.path.c_str());
    }
    if (ss.measured) {
      append(t, "   offset leaving it out %7.2f N", f.offset_n);
      if (std::isfinite(f.tare_offset_n)) append(t, ", after a tare %7.2f N", f.tare_offset_n);
    }
    append(t, "\n");
  }
  append(t,
         "    session offset std %.2f N over %g sessions, after a tare %.2f N over %g (%s): the tracker's prior is a\n"
         "    Student t of that many dof (a std from few sessions is uncertain itself)\n",
         p.session_offset_std_n, p.session_offset_dof, p.tare_offset_std_n, p.tare_offset_dof,
         ss.measured ? "leave one file out" : "defaults: one file cannot show them");
  if (p.rest_s <= 0.0)
    append(t, "    no file starts at rest: `lucid estimate --tare` will be refused with this calibration\n");
  append(t, "  f_i over the files: mean %.3f N, std %.3f N, integral time scale %.3f s\n", p.interaction_mean_n,
         cal.interaction_std_n, cal.interaction_time_scale_s);
  const auto& blocks = cal.interaction_blocks;
  if (!blocks.rows.empty()) {
    append(t, "    variance of a W-second mean of f_i (batch means):");
    for (const auto& b : blocks.rows) {
      append(t, " %gs %.2f (%zu blocks, fit %.2f)", b.block_s, b.variance, b.blocks, blocks.model(b.block_s));
    }
    append(t, " N^2\n");
  }
  if (p.offset_tracking) {
    append(t,
           "    offset tracking on: a session's long-run estimate is pulled towards %.3f N; W seconds of it have the\n"
           "    variance %.2f / W + %.1f / W^2 N^2 (%s); the %.2f N offset std is the prior, forgetting after %.0f s\n",
           p.interaction_mean_n, p.interaction_noise_n2_s, p.interaction_noise_n2_s2,
           blocks.fitted ? "fitted to the batch means" : "too few blocks: 2 T_int var(f_i) / W", p.session_offset_std_n,
           p.offset_forget_s);
    // The price: a steady push is taken for an offset as well. The share, from the tracker's
    // own step (offset_tracking_step) with this calibration's prior, evidence and forgetting.
    SystemConfig sc;
    sc.estimator.model = "agnostic";
    sc.calibration = p;
    const double dt = 1e-3;
    const auto ac = estimator::agnostic_config(sc, dt);
    for (const double push : {10.0, 30.0}) {
      append(t, "    a steady %.0f N push is taken for an offset by", push);
      estimator::agnostic::OffsetState<double> state;
      int step = 0;
      for (const double at : {1.0, 5.0, 20.0}) {
        for (; step * dt < at - 0.5 * dt; ++step) {
          estimator::agnostic::offset_tracking_step(ac.offset, ac.session_offset_std_n, ac.session_offset_dof, push,
                                                    state);
        }
        const double taken = estimator::agnostic::offset_taken(ac.offset, state, ac.session_offset_std_n);
        append(t, " %.0f %% after %g s%s", 100.0 * taken / push, at, at < 20.0 ? "," : "");
      }
      append(t, "\n");
    }
    append(t,
           "    (the estimate then reads less than the push, towards the mean: the robot yields less, never more)\n");
  } else if (!cal.offset_trackable) {
    r.warning = "f_i does not vary in the files: offset tracking is off";
  } else {
    append(t, "    offset tracking off (--no-offset-tracking)\n");
  }
  if (cal.variance_scale_measured) {
    append(t,
           "  var_f_i: the filter's own variance times %.2f (its error over the training rows, each file's mean "
           "taken off, against its variance), plus the offset's\n",
           p.force_variance_scale);
  }
  return r;
}

std::string calibration_toml(const CalibrationParams& params, const std::vector<std::string>& sources,
                             double train_fraction, const std::string& utc_date) {
  std::ostringstream out;
  out << "# lucid calibration, written by `lucid calibrate` at " << utc_date << " UTC\n# from:";
  for (const auto& f : sources) out << " " << f;
  out << "\n# train fraction " << train_fraction << "; load with `lucid estimate --calibration` or --config\n\n";
  out << "[estimator]\nmodel = \"agnostic\"\n\n[calibration]\n";
  for (const auto& row : calibration_table().rows()) out << row.key << " = " << row.show(params) << "\n";
  return out.str();
}

}  // namespace lucid::analysis
