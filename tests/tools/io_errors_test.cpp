// SPDX-License-Identifier: MIT
// Every writer of the lucid CLI on a full disk (/dev/full: every write fails with ENOSPC):
// the real executable exits 3 with "I/O error: PATH: No space left on device" and never says
// "wrote" or "exported". Before, each of these exited 0 over a 0-byte or cut file.
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <string>
#include <vector>

#include "testing/lcm_log_file.hpp"
#include "testing/process.hpp"

namespace lucid {
namespace {

/// Per test: ctest runs the tests of this file in parallel processes.
std::string temp(const std::string& name) {
  return ::testing::TempDir() + "/io_errors_" + ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" +
         name;
}

/// A recording that calibrate and replay accept: the robot driven by a sine, a load cell
/// (with `scored`, an estimate and the truth, for metrics).
std::string recording_csv(bool scored = false) {
  const std::string path = temp(scored ? "scored.csv" : "recording.csv");
  std::ofstream f(path);
  f << "t,x_r,v_r,a_r,f_r,f_int" << (scored ? ",f_i_est,f_i_true" : "") << "\n";
  const double mass_kg = 16.0, friction_n_s_per_m = 40.0;
  for (int k = 0; k < 3000; ++k) {
    const double t = 0.001 * k, w = 2 * M_PI * 0.7;
    const double x = 0.01 * std::sin(w * t), v = 0.01 * w * std::cos(w * t), a = -0.01 * w * w * std::sin(w * t);
    const double f_int = 5.0 * std::sin(2 * M_PI * 2.3 * t);
    const double f_r = mass_kg * a + friction_n_s_per_m * v - f_int;
    f << t << "," << x << "," << v << "," << a << "," << f_r << "," << f_int;
    if (scored) f << "," << f_int + 0.1 << "," << f_int;
    f << "\n";
  }
  return path;
}

/// 200 SENSOR samples in an lcm-logger log.
std::string small_log() {
  const std::string path = temp("small.lcmlog");
  lcm::LogFile log(path, "w");
  for (int k = 0; k < 200; ++k) {
    sensor_sample_t s{};
    s.seq = k;
    s.sample_utime = 1000 + 200 * k;
    s.x_r = 0.001 * k;
    s.valid = s.fresh = sensor_sample_t::X_R | sensor_sample_t::F_R | sensor_sample_t::F_I;
    testing::write_event(log, "SENSOR", s, s.sample_utime);
  }
  return path;
}

void expect_io_error(const std::vector<std::string>& args, const std::string& path, const std::string& name) {
  testing::ChildProcess p(LUCID_EXE, args, temp(name + ".out"));
  const int rc = p.wait(120.0);
  const std::string out = p.output();
  EXPECT_EQ(rc, 3) << out;
  EXPECT_NE(out.find("I/O error: " + path + ": No space left on device"), std::string::npos) << out;
  EXPECT_EQ(out.find("wrote"), std::string::npos) << out;
  EXPECT_EQ(out.find("exported"), std::string::npos) << out;
}

/// A directory whose `file` is /dev/full (tools that write into a directory).
std::string dir_with_full(const std::string& name, const std::string& file) {
  const std::string dir = temp(name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::filesystem::create_symlink("/dev/full", dir + "/" + file);
  return dir;
}

TEST(IoErrors, TuneOutput) { expect_io_error({"tune", "-o", "/dev/full"}, "/dev/full", "tune"); }

TEST(IoErrors, CalibrateOutput) {
  expect_io_error({"calibrate", recording_csv(), "-o", "/dev/full"}, "/dev/full", "calibrate");
}

TEST(IoErrors, EstimateCsvOutput) {  // the CSV writer (write_csv)
  expect_io_error({"estimate", small_log(), "--calibration", LUCID_SOURCE_DIR "/config/bench.toml", "-o", "/dev/full"},
                  "/dev/full", "estimate");
}

TEST(IoErrors, ExportMat) {  // libmatio itself reports success on /dev/full
  expect_io_error({"export", small_log(), "--format", "mat", "-o", "/dev/full"}, "/dev/full", "export_mat");
}

TEST(IoErrors, ExportCsv) {
  const std::string dir = dir_with_full("export_csv", "SENSOR.csv");
  expect_io_error({"export", small_log(), "-o", dir}, dir + "/SENSOR.csv", "export_csv");
}

TEST(IoErrors, MetricsJson) {
  expect_io_error({"metrics", recording_csv(true), "--json", "/dev/full"}, "/dev/full", "metrics");
}

TEST(IoErrors, ReplayLogAndCsvOutputs) {
  expect_io_error({"replay", small_log(), "-o", "/dev/full"}, "/dev/full", "replay_log");
  expect_io_error({"replay", recording_csv(), "-o", "/dev/full"}, "/dev/full", "replay_csv");
}

TEST(IoErrors, SweepOutputs) {
  const std::string dir = dir_with_full("sweep", "cases.txt");
  expect_io_error({"sweep", "--param", "robot.mass_kg=10,20", "--fresh", "--no-plot", "-o", dir}, dir + "/cases.txt",
                  "sweep");
}

TEST(IoErrors, AnOutputDirectoryThatCannotBeCreatedIsAnIoErrorNamingPathAndReason) {
  // /dev/null is not a directory: mkdir under it fails with ENOTDIR. An I/O error (exit 3),
  // not a configuration error (exit 2).
  for (const auto& [name, args] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"sweep_dir", {"sweep", "--param", "robot.mass_kg=10", "--no-plot", "-o", "/dev/null/sweep"}},
           {"export_dir", {"export", small_log(), "-o", "/dev/null/export"}}}) {
    testing::ChildProcess p(LUCID_EXE, args, temp(name + ".out"));
    EXPECT_EQ(p.wait(120.0), 3) << p.output();
    EXPECT_NE(p.output().find("I/O error: /dev/null/"), std::string::npos) << p.output();
    EXPECT_NE(p.output().find("Not a directory (create directory)"), std::string::npos) << p.output();
  }
}

}  // namespace
}  // namespace lucid
