// SPDX-License-Identifier: MIT
#pragma once
// The calibration procedure of `lucid calibrate`, testable without the executable: the
// attachment-agnostic model's robot dynamics (and optionally its strap and the regression
// pseudo-measurement) fitted on the training rows of recordings with a load cell, and the
// output lead chosen on those rows; plus the calibrated estimator over a recording, which
// `lucid estimate` runs on a CSV. Setup-time code (allocates, throws lucid::ConfigError).

#include <cmath>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "lucid/analysis/calibration_fits.hpp"
#include "lucid/config/config.hpp"
#include "lucid/estimator/agnostic_model.hpp"
#include "lucid/tools/csv.hpp"

namespace lucid::analysis {

/// The calibrated attachment-agnostic estimator over a recording (its load cell unused).
struct AgnosticRun {
  std::vector<double> f_i_est;  ///< per row, N; NaN until the estimator is initialised
  std::vector<double> var_f_i;  ///< per row, N^2; NaN likewise
  double dt_s = 0.0;            ///< the median sample period, s
  std::size_t rejected = 0;     ///< rows with a rejected (non-finite or gated) value
  /// With a tare (tare_s > 0): how it ended, its correction of the estimate (applied from
  /// tare_end_row on, as live), and the row it ended at.
  estimator::agnostic::TareStatus tare = estimator::agnostic::TareStatus::kNone;
  double tare_correction_n = 0.0;
  std::size_t tare_end_row = 0;
  double tracked_offset_n = 0.0;  ///< offset tracking: the offset taken off the estimate at the end, N
  double tracked_weight_s = 0.0;  ///< ... and the seconds of estimate behind it (after forgetting)
};
/// Columns by name (csv.hpp aliases): t, x_r, f_r required; xd_r, xdd_r, x_h, xd_h, xdd_h used
/// when present (x_h, xd_h required with a strap). `path` names the recording in errors.
/// tare_s > 0: a tare over the first tare_s seconds (agnostic_model.hpp's TareStatus); throws
/// ConfigError when it cannot be done (no rest in the calibration, the robot moved, too large).
[[nodiscard]] AgnosticRun run_agnostic(const tools::CsvTable& table, const SystemConfig& config,
                                       const std::string& path, double tare_s = 0.0);

struct FileDynamicsFit;

struct CalibrationOptions {
  double train_fraction = 1.0;             ///< fit on the first fraction of each file's rows
  double coulomb_velocity_m_per_s = 0.01;  ///< v_c of tanh(xd_r / v_c)
  bool strap = false;                      ///< also fit a linear strap (x_h, xd_h needed)
  bool regression = true;                  ///< also fit the regression pseudo-measurement
  bool offset_tracking = true;             ///< turn the session-offset tracker on (its statistics are measured anyway)
  double max_correlation_lag_s = 10.0;     ///< the integral time scale of f_i is summed up to this lag
  /// The block lengths whose batch means give the variance of a W-second mean of f_i (offset
  /// tracking's evidence; fit_block_variance), each used with at least min_blocks blocks.
  std::vector<double> interaction_block_lengths_s{0.5, 1.0, 2.0, 5.0, 10.0};
  std::size_t min_blocks = 8;
  /// Its terms by name (regression_term_names()); empty: the default, the terms that carry over
  /// to another session (f_r, xdd_r, xd_r, coulomb, one; xd_h, xdd_h when every file has the human side).
  std::vector<std::string> regression_terms;
  int lead_steps = 10;  ///< output leads tried: 0 .. lead_steps sample periods
  /// A file's rest period (the tare's reference): its first rows with |xd_r|, |xd_h| and
  /// |xdd_r|, |xdd_h| (where present) below these, if they last min_rest_s.
  double rest_velocity_tolerance_m_per_s = 0.005;
  double rest_acceleration_tolerance_m_per_s2 = 0.5;
  double min_rest_s = 0.2;
  /// Called with each file's and the joint dynamics fit as soon as they exist, before they are
  /// checked: a caller can show them also when the calibration is then refused.
  std::function<void(const std::vector<FileDynamicsFit>& files, const LinearFit& joint)> on_dynamics_fit;
};

struct FileDynamicsFit {
  std::string path;
  std::size_t rows = 0;  ///< training rows
  LinearFit fit;         ///< coef: m, b, F_c, f_0
};

/// What one regression term is worth: how much the regression's RMSE grows without it, within
/// the training rows and, with two or more recordings, on recordings it was not fitted on.
struct TermContribution {
  std::string name;
  double in_sample_n = 0.0;     ///< RMSE without the term - RMSE with it, on the training rows, N
  double across_files_n = 0.0;  ///< the same, leave one file out (NaN with a single recording), N
  /// It helps within the files and hurts across them: it will not carry over to another session.
  [[nodiscard]] bool does_not_carry_over() const { return in_sample_n > 0.0 && across_files_n < 0.0; }
};

struct RegressionFit {
  std::size_t terms = 0;    ///< basis terms fitted
  bool human_side = false;  ///< every file had x_h, xd_h and xdd_h
  LinearFit fit;
  double across_files_rmse_n = 0.0;  ///< the regression fitted on all files but one, on that one (NaN: one file)
  std::vector<TermContribution> contributions;  ///< per fitted term, in fit order
};

/// What changes between sessions: the force offset. Measured leaving one file out (the model
/// fitted on the other files, its mean error on this one: the session's offset), with two or
/// more recordings; with one, calibration_table()'s defaults stand.
struct FileSession {
  std::string path;
  double rest_s = 0.0;                  ///< its rest period at the start (0: none)
  double rest_force_n = 0.0;            ///< the load cell's mean over it, N
  double offset_n = std::nan("");       ///< the model fitted on the other files: mean error on this one, N
  double tare_offset_n = std::nan("");  ///< the same after a tare on its rest period, N (NaN: no rest)
};
struct SessionOffsets {
  bool measured = false;  ///< two or more recordings: the stds below come from them
  std::vector<FileSession> files;
  double offset_std_n = 0.0;       ///< RMS of offset_n
  double tare_offset_std_n = 0.0;  ///< RMS of tare_offset_n (files with a rest)
  std::size_t tared = 0;           ///< files with a rest (the sessions tare_offset_std_n comes from)
};

struct Calibration {
  CalibrationParams params;            ///< what `lucid estimate` loads
  std::vector<FileDynamicsFit> files;  ///< each file's own dynamics fit (a report)
  LinearFit joint;                     ///< the dynamics over every file: the one used
  std::optional<LinearFit> strap;      ///< coef: K, c, offset
  std::optional<RegressionFit> regression;
  SessionOffsets sessions;
  std::vector<double> lead_rmse_n;        ///< RMSE on the training rows per lead step
  double lead_step_s = 0.0;               ///< one lead step (the last file's mean period), s
  double interaction_std_n = 0.0;         ///< std of f_i over the training rows (about interaction_mean_n), N
  double interaction_time_scale_s = 0.0;  ///< T_int of f_i: each file's, weighted by its rows, s
  bool offset_trackable = false;          ///< f_i varies enough to tell an offset from (tracking possible)
  BlockVariance interaction_blocks;       ///< the variance of a W-second mean of f_i (offset tracking's evidence)
  bool variance_scale_measured = false;   ///< params.force_variance_scale was measured (measure_variance_scale)
};

/// What `lucid calibrate` prints about the sessions: each file's rest and offset, the offset
/// stds, the statistics of f_i and whether offset tracking is on; a warning when it had to be
/// turned off.
struct SessionReport {
  std::string text;     ///< lines, each ending in a newline
  std::string warning;  ///< empty, or one line without a newline
};
[[nodiscard]] SessionReport session_report(const Calibration& cal);

/// The regression's term names in agnostic_model.hpp's RegressionTerm order.
[[nodiscard]] const std::vector<std::string>& regression_term_names();

/// Fits the model on the first train_fraction of each table's rows (in order). Throws
/// ConfigError for a missing column, a table of fewer than 2 rows, fewer than 100 training rows
/// in all, or a non-positive mass.
[[nodiscard]] Calibration calibrate_agnostic(const std::vector<tools::CsvTable>& tables,
                                             const std::vector<std::string>& paths, const CalibrationOptions& options);

/// The TOML fragment `lucid estimate --calibration` (and --config) loads: estimator.model =
/// "agnostic" and every calibration key, under a comment naming the sources and the date.
[[nodiscard]] std::string calibration_toml(const CalibrationParams& params, const std::vector<std::string>& sources,
                                           double train_fraction, const std::string& utc_date);

}  // namespace lucid::analysis
