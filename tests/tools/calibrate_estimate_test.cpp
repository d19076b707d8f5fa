// SPDX-License-Identifier: MIT
// `lucid calibrate` and `lucid estimate` end to end on a synthetic recording with known truth:
// the plant simulator (independent code) with viscous friction, driven by its own actuator, at
// the IC2D rate and with the IC2D column names.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "lucid/config/config.hpp"
#include "lucid/plant_sim/sim_setup.hpp"
#include "lucid/tools/csv.hpp"
#include "testing/process.hpp"

namespace lucid {
namespace {

constexpr double kFriction = 40.0;  // N·s/m

std::string synthetic_recording(const std::string& name, bool human_acceleration = false) {
  SystemConfig c;
  c.loop.rate_hz = 1000.0;
  c.robot.viscous_friction_n_s_per_m = kFriction;
  c.sensors.imu_rate_hz = 1000.0;
  c.sensors.acceleration_noise_m_per_s2 = 0.05;
  c.sensors.force_noise_n = 0.0;
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  tools::CsvTable t;
  t.columns = {"t", "x_r", "v_r", "a_r", "x_h", "v_h", "f_r", "f_int"};
  if (human_acceleration) t.columns.emplace_back("a_h");
  t.data.assign(t.columns.size(), {});
  for (int k = 0; k < 30000; ++k) {
    const auto m = sim.measure();
    const double values[] = {sim.time_s(), m.x_r, m.xd_r, m.xdd_r, m.x_h, m.xd_h, m.f_r, m.f_i, m.xdd_h};
    for (std::size_t i = 0; i < t.columns.size(); ++i) t.data[i].push_back(values[i]);
    t.lines.push_back(static_cast<std::size_t>(k) + 2);
    const double s = sim.time_s();
    sim.advance(60.0 * std::sin(2 * M_PI * 0.7 * s) + 25.0 * std::sin(2 * M_PI * 2.3 * s + 1.0));
  }
  const std::string path = ::testing::TempDir() + "/" + name;
  tools::write_csv(path, t);
  return path;
}

TEST(LucidCli, CalibrateRecoversTheRobotAndEstimateTracksTheForce) {
  const std::string csv = synthetic_recording("synthetic.csv");
  const std::string cal = ::testing::TempDir() + "/synthetic_cal.toml";
  const std::string out = ::testing::TempDir() + "/synthetic_out.csv";
  testing::ChildProcess calibrate(LUCID_EXE, {"calibrate", csv, "--train-fraction", "0.6", "-o", cal},
                                  ::testing::TempDir() + "/calibrate.log");
  ASSERT_EQ(calibrate.wait(60.0), 0) << calibrate.output();
  SystemConfig fitted;
  ConfigSchema schema(fitted);
  schema.apply_file(cal);
  EXPECT_EQ(fitted.estimator.model, "agnostic");
  EXPECT_NEAR(fitted.calibration.effective_mass_kg, 16.0, 0.16);  // the plant's m_r, within 1 %
  EXPECT_NEAR(fitted.calibration.viscous_n_s_per_m, kFriction, 2.0);
  EXPECT_NEAR(fitted.calibration.force_offset_n, 0.0, 0.5);

  testing::ChildProcess estimate(LUCID_EXE, {"estimate", csv, "--calibration", cal, "-o", out},
                                 ::testing::TempDir() + "/estimate.log");
  ASSERT_EQ(estimate.wait(60.0), 0) << estimate.output();
  const auto t = tools::read_csv(out);
  ASSERT_EQ(t.rows(), 30000U);
  const auto& est = t.data[t.require({"f_i_est"}, out)];
  const auto& truth = t.data[t.require({"f_int"}, out)];
  const auto& var = t.data[t.require({"var_f_i"}, out)];
  double se = 0, st = 0;
  for (std::size_t k = 18000; k < t.rows(); ++k) {  // the 40 % the fit did not see
    se += (est[k] - truth[k]) * (est[k] - truth[k]);
    st += truth[k] * truth[k];
    ASSERT_GT(var[k], 0.0);
  }
  const double rmse = std::sqrt(se / 12000.0), rms = std::sqrt(st / 12000.0);
  EXPECT_LT(rmse, 0.05 * rms) << "RMSE " << rmse << " N, RMS f_i " << rms << " N";
  EXPECT_NE(t.find({"x_h"}), -1);  // inputs are kept next to the estimates
}

double holdout_rmse(const std::string& out) {
  const auto t = tools::read_csv(out);
  const auto& est = t.data[t.require({"f_i_est"}, out)];
  const auto& truth = t.data[t.require({"f_int"}, out)];
  double se = 0;
  for (std::size_t k = 18000; k < t.rows(); ++k) se += (est[k] - truth[k]) * (est[k] - truth[k]);
  return std::sqrt(se / static_cast<double>(t.rows() - 18000));
}

TEST(LucidCli, RegressionFindsTheStrapWhenTheHumanSideIsRecorded) {
  // In the simulator f_i = K u + c u' exactly: with x_h, v_h and a_h recorded, the regression
  // has the strap among its terms and beats the robot-dynamics-only calibration.
  const std::string csv = synthetic_recording("synthetic_human.csv", true);
  const std::string dir = ::testing::TempDir();
  double rmse[2] = {0, 0};
  for (int with = 0; with < 2; ++with) {
    const std::string cal = dir + "/human_cal_" + std::to_string(with) + ".toml";
    const std::string out = dir + "/human_out_" + std::to_string(with) + ".csv";
    std::vector<std::string> args = {"calibrate", csv, "--train-fraction", "0.6", "-o", cal};
    if (with == 0) args.emplace_back("--no-regression");
    // The deflection is not a default term (it carries an encoder zero): named here.
    if (with == 1) args.insert(args.end(), {"--terms", "f_r,xdd_r,xd_r,coulomb,one,xd_h,xdd_h,deflection"});
    testing::ChildProcess calibrate(LUCID_EXE, args, dir + "/calibrate_human.log");
    ASSERT_EQ(calibrate.wait(60.0), 0) << calibrate.output();
    SystemConfig fitted;
    ConfigSchema schema(fitted);
    schema.apply_file(cal);
    EXPECT_EQ(fitted.calibration.regression_enabled, with == 1);
    if (with == 1) {
      // f_i has several exact representations here (the strap, or f_r - m a_r - b v_r), so the
      // coefficients are not unique: the fit residual is the check.
      EXPECT_EQ(fitted.calibration.regression_coefficients.size(), 11U);
      EXPECT_LT(fitted.calibration.regression_std_n, 1.0);
    }
    // Within the calibration's own session, where the offset is known: what the regression adds
    // to the model is compared without offset tracking's own noise (AgnosticOffset.* test that).
    testing::ChildProcess estimate(LUCID_EXE,
                                   {"estimate", csv, "--calibration", cal, "--no-offset-tracking", "-o", out},
                                   dir + "/estimate_human.log");
    ASSERT_EQ(estimate.wait(60.0), 0) << estimate.output();
    rmse[with] = holdout_rmse(out);
  }
  EXPECT_LT(rmse[1], 0.5 * rmse[0]) << "regression " << rmse[1] << " N vs dynamics only " << rmse[0] << " N";
}

TEST(LucidCli, ErrorsNameTheProblem) {
  const std::string bad = ::testing::TempDir() + "/nocell.csv";
  std::FILE* f = std::fopen(bad.c_str(), "w");
  std::fputs("t,x_r,v_r,a_r,f_r\n0,0,0,0,0\n", f);
  std::fclose(f);
  testing::ChildProcess p(LUCID_EXE, {"calibrate", bad, "-o", ::testing::TempDir() + "/x.toml"},
                          ::testing::TempDir() + "/nocell.log");
  EXPECT_EQ(p.wait(30.0), 2);
  EXPECT_NE(p.output().find("missing column f_i or f_int"), std::string::npos) << p.output();
  testing::ChildProcess q(LUCID_EXE, {"estimate", bad, "-o", "/tmp/x.csv"}, ::testing::TempDir() + "/nocal.log");
  EXPECT_EQ(q.wait(30.0), 2);
  EXPECT_NE(q.output().find("--calibration is required"), std::string::npos) << q.output();
}

}  // namespace
}  // namespace lucid
