// SPDX-License-Identifier: MIT
// The calibration procedure against recordings built from the model's own equations with known
// parameters (no simulator, no noise): the fit must give them back, the TOML it writes must load
// back to the same values, and bad recordings must be refused with a message naming why.
#include "lucid/analysis/calibration.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace lucid::analysis {
namespace {

struct Truth {
  double mass_kg = 7.5;
  double viscous_n_s_per_m = 12.0;
  double coulomb_n = 3.0;
  double offset_n = -4.0;
  double stiffness_n_per_m = 2500.0;
  double damping_n_s_per_m = 30.0;
  double strap_offset_n = 1.5;
};
constexpr double kCoulombVelocity = 0.01;
constexpr double kRateHz = 1000.0;

/// x_r, x_h: sums of sines; f_i from the strap, f_r from the robot's dynamics, exactly.
tools::CsvTable recording(const Truth& p, std::size_t rows, double mass_scale = 1.0) {
  tools::CsvTable t;
  t.columns = {"t", "x_r", "v_r", "a_r", "x_h", "v_h", "a_h", "f_r", "f_int"};
  t.data.assign(t.columns.size(), {});
  for (std::size_t k = 0; k < rows; ++k) {
    const double s = static_cast<double>(k) / kRateHz;
    const double w1 = 2 * M_PI * 0.7, w2 = 2 * M_PI * 2.3;
    const double x_r = 0.05 * std::sin(w1 * s) + 0.01 * std::sin(w2 * s + 1.0);
    const double v_r = 0.05 * w1 * std::cos(w1 * s) + 0.01 * w2 * std::cos(w2 * s + 1.0);
    const double a_r = -0.05 * w1 * w1 * std::sin(w1 * s) - 0.01 * w2 * w2 * std::sin(w2 * s + 1.0);
    const double x_h = 0.048 * std::sin(w1 * s - 0.05);
    const double v_h = 0.048 * w1 * std::cos(w1 * s - 0.05);
    const double a_h = -0.048 * w1 * w1 * std::sin(w1 * s - 0.05);
    const double f_i = p.stiffness_n_per_m * (x_r - x_h) + p.damping_n_s_per_m * (v_r - v_h) + p.strap_offset_n;
    const double f_r = f_i + mass_scale * p.mass_kg * a_r + p.viscous_n_s_per_m * v_r +
                       p.coulomb_n * std::tanh(v_r / kCoulombVelocity) + p.offset_n;
    const double row[] = {s, x_r, v_r, a_r, x_h, v_h, a_h, f_r, f_i};
    for (std::size_t i = 0; i < t.columns.size(); ++i) t.data[i].push_back(row[i]);
    t.lines.push_back(k + 2);
  }
  return t;
}

CalibrationOptions options(bool strap) {
  CalibrationOptions o;
  o.coulomb_velocity_m_per_s = kCoulombVelocity;
  o.strap = strap;
  o.train_fraction = 0.5;
  o.lead_steps = 3;
  return o;
}

TEST(Calibration, RecoversTheRobotAndTheStrapFromTheirOwnEquations) {
  const Truth p;
  const Calibration cal = calibrate_agnostic({recording(p, 8000)}, {"a.csv"}, options(true));
  EXPECT_NEAR(cal.params.effective_mass_kg, p.mass_kg, 1e-6);
  EXPECT_NEAR(cal.params.viscous_n_s_per_m, p.viscous_n_s_per_m, 1e-6);
  EXPECT_NEAR(cal.params.coulomb_n, p.coulomb_n, 1e-6);
  EXPECT_NEAR(cal.params.force_offset_n, p.offset_n, 1e-6);
  EXPECT_NEAR(cal.params.strap_stiffness_n_per_m, p.stiffness_n_per_m, 1e-4);
  EXPECT_NEAR(cal.params.strap_damping_n_s_per_m, p.damping_n_s_per_m, 1e-4);
  EXPECT_NEAR(cal.params.strap_offset_n, p.strap_offset_n, 1e-6);
  EXPECT_TRUE(cal.params.strap_enabled);
  EXPECT_EQ(cal.params.fit_samples, 4000);  // the first half of 8000 rows
  ASSERT_EQ(cal.files.size(), 1U);
  EXPECT_EQ(cal.files[0].rows, 4000U);
  EXPECT_LT(cal.joint.residual_rms, 1e-6);
  ASSERT_TRUE(cal.regression.has_value());
  EXPECT_TRUE(cal.regression->human_side);
  EXPECT_EQ(cal.regression->terms, 7U);  // the default: no absolute position, no deflection
  EXPECT_TRUE(cal.params.regression_enabled);
  // The lead chosen is the best of those tried, in sample periods of the recording.
  ASSERT_EQ(cal.lead_rmse_n.size(), 4U);
  EXPECT_NEAR(cal.lead_step_s, 1.0 / kRateHz, 1e-12);
  std::size_t best = 0;
  for (std::size_t i = 1; i < cal.lead_rmse_n.size(); ++i) best = cal.lead_rmse_n[i] < cal.lead_rmse_n[best] ? i : best;
  EXPECT_DOUBLE_EQ(cal.params.output_lead_s, static_cast<double>(best) * cal.lead_step_s);
}

TEST(Calibration, PerFileFitsSeeEachFilesOwnDynamics) {
  Truth heavy;
  heavy.mass_kg = 9.0;
  CalibrationOptions o = options(false);
  o.regression = false;
  const Calibration cal = calibrate_agnostic({recording(Truth{}, 4000), recording(heavy, 4000)}, {"a", "b"}, o);
  ASSERT_EQ(cal.files.size(), 2U);
  EXPECT_NEAR(cal.files[0].fit.coef(0), 7.5, 1e-6);
  EXPECT_NEAR(cal.files[1].fit.coef(0), 9.0, 1e-6);
  EXPECT_GT(cal.params.effective_mass_kg, 7.5);  // the joint fit lies between
  EXPECT_LT(cal.params.effective_mass_kg, 9.0);
  EXPECT_FALSE(cal.regression.has_value());
  EXPECT_FALSE(cal.strap.has_value());
}

TEST(Calibration, TheWrittenTomlLoadsBackToTheSameValues) {
  const Calibration cal = calibrate_agnostic({recording(Truth{}, 4000)}, {"a.csv"}, options(true));
  const std::string toml = calibration_toml(cal.params, {"a.csv"}, 0.5, "2026-12-15 12:00:00");
  EXPECT_NE(toml.find("# from: a.csv"), std::string::npos);
  SystemConfig loaded;
  ConfigSchema schema(loaded);
  schema.apply_text(toml, "cal.toml");
  EXPECT_EQ(loaded.estimator.model, "agnostic");
  SystemConfig expected;
  expected.calibration = cal.params;
  const ConfigSchema expected_schema(expected);
  for (const auto& e : expected_schema.entries()) {
    if (e.key.rfind("calibration.", 0) != 0) continue;
    EXPECT_EQ(schema.find(e.key)->show(), e.show()) << e.key;
  }
}

TEST(Calibration, TheCalibratedEstimatorTracksTheForceWithoutTheLoadCell) {
  const tools::CsvTable t = recording(Truth{}, 8000);
  const Calibration cal = calibrate_agnostic({t}, {"a.csv"}, options(false));
  SystemConfig c;
  c.estimator.model = "agnostic";
  c.controller.signal_source = "sensor";
  c.calibration = cal.params;
  const AgnosticRun run = run_agnostic(t, c, "a.csv");
  ASSERT_EQ(run.f_i_est.size(), t.rows());
  EXPECT_NEAR(run.dt_s, 1.0 / kRateHz, 1e-12);
  const auto& f_i = t.data[8];
  double sse = 0.0, ss = 0.0;
  for (std::size_t k = t.rows() / 2; k < t.rows(); ++k) {  // the held-out half
    sse += (run.f_i_est[k] - f_i[k]) * (run.f_i_est[k] - f_i[k]);
    ss += f_i[k] * f_i[k];
  }
  EXPECT_LT(std::sqrt(sse / ss), 0.05);  // within 5 % of the force's RMS
  // The variance scale (measure_variance_scale): the filter's error over its own variance on the
  // training rows (the first half here; its first 10 % skipped), the file's mean error taken off.
  ASSERT_TRUE(cal.variance_scale_measured);
  SystemConfig own = c;
  own.calibration.offset_tracking = false;
  own.calibration.session_offset_std_n = 0.0;
  own.calibration.force_variance_scale = 1.0;
  const AgnosticRun plain = run_agnostic(t, own, "a.csv");
  double sum = 0.0, sq = 0.0, var = 0.0;
  std::size_t n = 0;
  for (std::size_t k = t.rows() / 2 / 10; k < t.rows() / 2; ++k, ++n) {
    const double e = plain.f_i_est[k] - f_i[k];
    sum += e;
    sq += e * e;
    var += plain.var_f_i[k];
  }
  const double scale = std::clamp((sq - sum * sum / static_cast<double>(n)) / var, 1e-3, 1e3);
  EXPECT_NEAR(cal.params.force_variance_scale, scale, 1e-9 * scale);
  own.calibration.force_variance_scale = scale;
  const AgnosticRun scaled = run_agnostic(t, own, "a.csv");
  for (std::size_t k = 0; k < t.rows(); k += 97) {
    if (std::isfinite(plain.var_f_i[k])) {
      EXPECT_NEAR(scaled.var_f_i[k], scale * plain.var_f_i[k], 1e-9) << k;
    }
  }
}

TEST(Calibration, RefusesRecordingsItCannotFit) {
  const auto message = [](const std::vector<tools::CsvTable>& tables, const CalibrationOptions& o) {
    try {
      std::vector<std::string> paths(tables.size(), "bad.csv");
      (void)calibrate_agnostic(tables, paths, o);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({recording(Truth{}, 150)}, options(false)).find("only 75 rows to fit"), std::string::npos);
  tools::CsvTable no_force = recording(Truth{}, 1000);
  no_force.columns.back() = "load";
  EXPECT_NE(message({no_force}, options(false)).find("f_i"), std::string::npos);
  EXPECT_NE(message({recording(Truth{}, 4000, -1.0)}, options(false)).find("non-positive mass"), std::string::npos);
  // A file with a single valid row among good ones: the rows in all would do, that file not.
  EXPECT_NE(message({recording(Truth{}, 4000), recording(Truth{}, 1)}, options(false)).find("has 1 valid rows"),
            std::string::npos);
}

TEST(Calibration, TheDynamicsFitIsShownAlsoWhenItIsRefused) {
  CalibrationOptions o = options(false);
  double shown_mass = 0.0;
  o.on_dynamics_fit = [&shown_mass](const std::vector<FileDynamicsFit>& files, const LinearFit& joint) {
    EXPECT_EQ(files.size(), 1U);
    shown_mass = joint.coef(0);
  };
  EXPECT_THROW((void)calibrate_agnostic({recording(Truth{}, 4000, -1.0)}, {"a.csv"}, o), ConfigError);
  EXPECT_NEAR(shown_mass, -7.5, 1e-6);
}

/// The recording with its robot encoder zeroed elsewhere (another session's homing).
tools::CsvTable with_encoder_zero(tools::CsvTable t, double zero_m) {
  for (double& x : t.data[1]) x += zero_m;  // x_r
  return t;
}

TEST(Calibration, AnOffsetInvariantRegressionCarriesOverAndSaysSo) {
  const Truth p;
  const std::vector<tools::CsvTable> tables = {with_encoder_zero(recording(p, 4000), 0.0),
                                               with_encoder_zero(recording(p, 4000), 0.08),
                                               with_encoder_zero(recording(p, 4000), -0.05)};
  CalibrationOptions o = options(false);
  o.regression_terms = {"f_r", "xdd_r", "xd_r", "coulomb", "one"};
  const Calibration cal = calibrate_agnostic(tables, {"a.csv", "b.csv", "c.csv"}, o);
  ASSERT_TRUE(cal.regression);
  const RegressionFit& r = *cal.regression;
  EXPECT_EQ(r.terms, 5U);
  EXPECT_LT(r.across_files_rmse_n, 1e-6);  // exact on a file it never saw: nothing depends on the zero
  ASSERT_EQ(r.contributions.size(), 5U);
  for (const auto& c : r.contributions) EXPECT_FALSE(c.does_not_carry_over()) << c.name;
  EXPECT_EQ(r.contributions[0].name, "f_r");
  EXPECT_GT(r.contributions[0].across_files_n, 1.0);  // f_i is f_r minus the dynamics: f_r matters
}

TEST(Calibration, AnAbsolutePositionTermIsFlaggedWhenItDoesNotCarryOver) {
  // A force that looks like a function of the encoder reading within each session, while the
  // encoder's zero moves between sessions: in the files it helps, across them it hurts.
  const Truth p;
  std::vector<tools::CsvTable> tables;
  for (const double zero_m : {0.0, 0.0, 0.12}) {
    tools::CsvTable t = recording(p, 4000);
    for (std::size_t k = 0; k < t.rows(); ++k) {  // f_int = 400 N/m x_r (true), f_r from the robot's dynamics
      const double f_i = 400.0 * t.data[1][k], v = t.data[2][k], a = t.data[3][k];
      t.data[8][k] = f_i;
      t.data[7][k] =
          f_i + p.mass_kg * a + p.viscous_n_s_per_m * v + p.coulomb_n * std::tanh(v / kCoulombVelocity) + p.offset_n;
    }
    tables.push_back(with_encoder_zero(t, zero_m));
  }
  CalibrationOptions o = options(false);
  o.regression_terms = {"one", "p"};
  const Calibration cal = calibrate_agnostic(tables, {"a.csv", "b.csv", "c.csv"}, o);
  ASSERT_TRUE(cal.regression);
  ASSERT_EQ(cal.regression->contributions.size(), 2U);
  const TermContribution& position = cal.regression->contributions[1];
  EXPECT_EQ(position.name, "p");
  EXPECT_GT(position.in_sample_n, 0.0);
  EXPECT_LT(position.across_files_n, 0.0);
  EXPECT_TRUE(position.does_not_carry_over());
}

TEST(Calibration, TheDefaultTermsIgnoreTheEncoderZerosOnEitherSide) {
  // Another session: both encoders homed elsewhere. The default calibration's estimate must not
  // move at all (no absolute position, no deflection among its terms).
  const Truth p;
  const tools::CsvTable t = recording(p, 8000);
  const Calibration cal = calibrate_agnostic({t}, {"a.csv"}, options(false));
  ASSERT_TRUE(cal.regression);
  EXPECT_TRUE(cal.regression->human_side);
  tools::CsvTable moved = with_encoder_zero(t, 0.08);
  for (double& x : moved.data[4]) x -= 0.05;  // x_h
  SystemConfig c;
  c.estimator.model = "agnostic";
  c.controller.signal_source = "sensor";
  c.calibration = cal.params;
  const AgnosticRun same = run_agnostic(t, c, "a.csv"), other = run_agnostic(moved, c, "b.csv");
  double worst = 0.0;
  for (std::size_t k = 100; k < t.rows(); ++k) worst = std::max(worst, std::fabs(same.f_i_est[k] - other.f_i_est[k]));
  EXPECT_LT(worst, 1e-6) << "the estimate moved with the encoder zeros";
}

/// `rest_rows` rows of robot and human at rest before the recording: f_i = rest_force_n,
/// f_r = f_i + the force offset (nothing moves: no friction).
tools::CsvTable with_rest(const tools::CsvTable& t, std::size_t rest_rows, double rest_force_n, double offset_n) {
  tools::CsvTable out;
  out.columns = t.columns;
  out.data.assign(t.columns.size(), {});
  for (std::size_t k = 0; k < rest_rows + t.rows(); ++k) {
    const double s = static_cast<double>(k) / kRateHz;
    if (k < rest_rows) {
      const double row[] = {s, t.data[1][0], 0.0, 0.0, t.data[4][0], 0.0, 0.0, rest_force_n + offset_n, rest_force_n};
      for (std::size_t i = 0; i < t.columns.size(); ++i) out.data[i].push_back(row[i]);
    } else {
      for (std::size_t i = 0; i < t.columns.size(); ++i) out.data[i].push_back(t.data[i][k - rest_rows]);
      out.data[0].back() = s;
    }
    out.lines.push_back(k + 2);
  }
  return out;
}

TEST(Calibration, TheSessionOffsetsAreMeasuredLeavingOneFileOut) {
  // Three sessions whose force sensors disagree by -4, 0 and +5 N, each starting with 0.5 s at
  // rest. Fitted on the other two, a session's mean error is its offset minus theirs (the
  // recordings are otherwise the same, so the fit is exact up to that constant).
  const double offsets[] = {-4.0, 0.0, 5.0};
  const double rest_force[] = {2.0, 2.0, 3.5};
  std::vector<tools::CsvTable> tables;
  for (int f = 0; f < 3; ++f) {
    Truth p;
    p.offset_n = offsets[f];
    tables.push_back(with_rest(recording(p, 4000), 500, rest_force[f], offsets[f]));
  }
  CalibrationOptions o = options(false);
  o.regression = false;
  o.train_fraction = 1.0;
  const Calibration cal = calibrate_agnostic(tables, {"a", "b", "c"}, o);
  const SessionOffsets& s = cal.sessions;
  ASSERT_TRUE(s.measured);
  ASSERT_EQ(s.files.size(), 3U);
  double sq = 0.0, tare_sq = 0.0;
  for (int f = 0; f < 3; ++f) {
    const double others = (offsets[0] + offsets[1] + offsets[2] - offsets[f]) / 2.0;
    const double others_rest = (rest_force[0] + rest_force[1] + rest_force[2] - rest_force[f]) / 2.0;
    const FileSession& fs = s.files[static_cast<std::size_t>(f)];
    EXPECT_NEAR(fs.rest_s, 499.0 / kRateHz, 1e-9);
    EXPECT_NEAR(fs.rest_force_n, rest_force[f], 1e-9);
    EXPECT_NEAR(fs.offset_n, offsets[f] - others, 1e-6) << f;
    // A tare removes the offset; what is left is how far this rest force is from the others'.
    EXPECT_NEAR(fs.tare_offset_n, others_rest - rest_force[f], 1e-6) << f;
    sq += fs.offset_n * fs.offset_n;
    tare_sq += fs.tare_offset_n * fs.tare_offset_n;
  }
  EXPECT_NEAR(cal.params.session_offset_std_n, std::sqrt(sq / 3.0), 1e-9);
  EXPECT_NEAR(cal.params.tare_offset_std_n, std::sqrt(tare_sq / 3.0), 1e-9);
  // Each std comes from three sessions: the tracker's prior is a t of 3 dof.
  EXPECT_EQ(cal.params.session_offset_dof, 3.0);
  EXPECT_EQ(cal.params.tare_offset_dof, 3.0);
  EXPECT_NE(session_report(cal).text.find("over 3 sessions"), std::string::npos) << session_report(cal).text;
  EXPECT_NEAR(cal.params.rest_force_n, 2.5, 1e-9);
  // One file cannot show the offsets between sessions: the defaults stand.
  const Calibration one = calibrate_agnostic({tables[0]}, {"a"}, o);
  EXPECT_FALSE(one.sessions.measured);
  EXPECT_EQ(one.params.session_offset_std_n, CalibrationParams{}.session_offset_std_n);
  EXPECT_EQ(one.params.session_offset_dof, CalibrationParams{}.session_offset_dof);
  EXPECT_NEAR(one.params.rest_force_n, 2.0, 1e-9);
}

TEST(Calibration, TheRegressionsSessionOffsetsAreMeasuredTheSameWay) {
  // The regression's error in f_i is (its fit - the load cell), the dynamics' the other way
  // round: the same offsets must come out. Three sessions whose load cells read -3, 0 and +4 N
  // off, with terms that hold f_i exactly (the strap): the fit on two is exact up to their
  // mean offset.
  const double offsets[] = {-3.0, 0.0, 4.0};
  std::vector<tools::CsvTable> tables;
  for (const double o : offsets) {
    tools::CsvTable t = recording(Truth{}, 4000);
    for (double& f : t.data[8]) f += o;  // f_int
    tables.push_back(t);
  }
  CalibrationOptions o = options(false);
  o.train_fraction = 1.0;
  o.regression_terms = {"deflection", "xd_r", "xd_h", "one"};
  const Calibration cal = calibrate_agnostic(tables, {"a", "b", "c"}, o);
  ASSERT_TRUE(cal.sessions.measured);
  double sq = 0.0;
  for (int f = 0; f < 3; ++f) {
    const double others = (offsets[0] + offsets[1] + offsets[2] - offsets[f]) / 2.0;
    const FileSession& fs = cal.sessions.files[static_cast<std::size_t>(f)];
    EXPECT_NEAR(fs.offset_n, others - offsets[f], 1e-6) << f;  // the estimate reads the others' offset
    EXPECT_TRUE(std::isnan(fs.tare_offset_n));                 // no rest in these files
    sq += fs.offset_n * fs.offset_n;
  }
  EXPECT_NEAR(cal.params.session_offset_std_n, std::sqrt(sq / 3.0), 1e-9);
  EXPECT_EQ(cal.params.rest_s, 0.0);
  EXPECT_EQ(cal.params.tare_offset_std_n, CalibrationParams{}.tare_offset_std_n);
}

TEST(Calibration, ATareOnAnotherSessionRemovesItsOffset) {
  Truth p;
  const tools::CsvTable cal_file = with_rest(recording(p, 8000), 1000, 2.0, p.offset_n);
  CalibrationOptions o = options(false);
  o.regression = false;
  const Calibration cal = calibrate_agnostic({cal_file}, {"a.csv"}, o);
  p.offset_n += 6.0;  // the next session's force sensor reads 6 N more
  const tools::CsvTable next = with_rest(recording(p, 8000), 1000, 2.0, p.offset_n);
  SystemConfig c;
  c.estimator.model = "agnostic";
  c.controller.signal_source = "sensor";
  c.calibration = cal.params;
  const auto bias = [&](const AgnosticRun& r) {
    double sum = 0.0;
    for (std::size_t k = 2000; k < next.rows(); ++k) sum += r.f_i_est[k] - next.data[8][k];
    return sum / static_cast<double>(next.rows() - 2000);
  };
  ASSERT_TRUE(c.calibration.offset_tracking);  // lucid calibrate's default
  const AgnosticRun tracked = run_agnostic(next, c, "b.csv");
  EXPECT_LT(std::fabs(bias(tracked)), 3.0);  // 8 s of the session: tracking has taken most of the 6 N
  c.calibration.offset_tracking = false;     // the tare alone from here
  const AgnosticRun plain = run_agnostic(next, c, "b.csv");
  EXPECT_NEAR(bias(plain), 6.0, 0.3);
  const AgnosticRun tared = run_agnostic(next, c, "b.csv", 0.5);
  EXPECT_EQ(tared.tare, estimator::agnostic::TareStatus::kDone);
  EXPECT_NEAR(tared.tare_correction_n, -6.0, 0.3);
  EXPECT_NEAR(bias(tared), 0.0, 0.3);
  // Longer than the rest: the robot moves during the tare, which is refused by name.
  try {
    (void)run_agnostic(next, c, "b.csv", 2.0);
    ADD_FAILURE() << "a tare over a moving robot was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("moved during the tare"), std::string::npos) << e.what();
  }
}

TEST(Calibration, RefusesUnknownOrRepeatedRegressionTerms) {
  const Truth p;
  CalibrationOptions o = options(false);
  for (const std::vector<std::string>& terms :
       {std::vector<std::string>{"f_r", "x_r"}, std::vector<std::string>{"one", "one"}}) {
    o.regression_terms = terms;
    try {
      (void)calibrate_agnostic({recording(p, 2000)}, {"a.csv"}, o);
      ADD_FAILURE() << "accepted " << terms.back();
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(terms.back()), std::string::npos) << e.what();
    }
  }
}

TEST(Calibration, OffsetTrackingGetsTheMeanVarianceAndTimeScaleOfTheLoadCell) {
  const tools::CsvTable a = recording(Truth{}, 6000), b = recording(Truth{}, 4000);
  CalibrationOptions o = options(false);
  o.train_fraction = 1.0;                 // every row: the reference below sums them all
  o.interaction_block_lengths_s.clear();  // no batch means: the white-noise approximation (below)
  const Calibration cal = calibrate_agnostic({a, b}, {"a.csv", "b.csv"}, o);
  // Independent reference: the pooled mean and variance of f_int computed here.
  double sum = 0.0, sq = 0.0;
  std::size_t n = 0;
  for (const auto* t : {&a, &b}) {
    for (double v : t->data[8]) {
      sum += v;
      sq += v * v;
      ++n;
    }
  }
  const double mean = sum / static_cast<double>(n), var = sq / static_cast<double>(n) - mean * mean;
  EXPECT_TRUE(cal.params.offset_tracking);
  EXPECT_NEAR(cal.params.interaction_mean_n, mean, 1e-9);
  EXPECT_NEAR(cal.interaction_std_n * cal.interaction_std_n, var, 1e-6 * var);
  EXPECT_GT(cal.interaction_time_scale_s, 0.01);
  EXPECT_LT(cal.interaction_time_scale_s, 1.0);  // the 0.7 Hz part dominates: about 1 / (2 pi 0.7) s
  EXPECT_NEAR(cal.params.interaction_noise_n2_s, 2.0 * cal.interaction_time_scale_s * var, 1e-6 * var);
  EXPECT_NE(session_report(cal).text.find("offset tracking on"), std::string::npos) << session_report(cal).text;
  CalibrationOptions off = options(false);
  off.offset_tracking = false;
  const Calibration untracked = calibrate_agnostic({a}, {"a.csv"}, off);
  EXPECT_FALSE(untracked.params.offset_tracking);
  EXPECT_NE(session_report(untracked).text.find("offset tracking off"), std::string::npos);
  EXPECT_TRUE(session_report(untracked).warning.empty());
  const std::string long_path = std::string(600, 'd') + "/a.csv";  // longer than any fixed line buffer
  const Calibration named = calibrate_agnostic({a}, {long_path}, off);
  EXPECT_NE(session_report(named).text.find(long_path + " "), std::string::npos);
}

}  // namespace
}  // namespace lucid::analysis
