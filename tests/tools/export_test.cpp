// SPDX-License-Identifier: MIT
// `lucid export` and the decoded log reader on logs written by lcm::LogFile with the
// generated C++ types (independent of the schema decoder): CSV and .mat hold exactly the
// values written; unknown channels, other types on known channels, damaged messages and a run
// record with other fingerprints are each reported with their position, the rest is exported.
#include <gtest/gtest.h>

#include <matio.h>
#include <cmath>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/run_info_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <sstream>
#include <vector>

#include "lucid/tools/csv.hpp"
#include "lucid/tools/decoded_log.hpp"
#include "testing/lcm_log_file.hpp"
#include "testing/process.hpp"

namespace lucid {
namespace {

using testing::write_event;

sensor_sample_t sample(int k) {
  sensor_sample_t s{};
  s.utime = 1000 + k;
  s.sample_utime = 2000 + 200 * k;
  s.seq = k;
  s.x_r = 0.001 * k;
  s.f_r = -std::sqrt(2.0) * k;
  s.xdd_h = k == 3 ? std::nan("") : 1e-9 * k;
  s.valid = 0x7f;
  s.fresh = k % 2;
  return s;
}

/// 20 samples, 20 estimates, a run record, a command, noise on other channels.
std::string write_log(const std::string& name, bool damage) {
  const std::string path = ::testing::TempDir() + "/" + name;
  lcm::LogFile log(path, "w");
  run_info_t info{};
  info.tool = "test \"quoted\", with comma";
  info.config_toml = "[robot]\nmass_kg = 2.0\n";
  info.num_types = 1;
  info.type_names = {"lucid.estimate_t"};
  info.type_fingerprints = {damage ? 42 : static_cast<int64_t>(estimate_t::getHash())};
  write_event(log, "RUN_INFO", info, 10);
  for (int k = 0; k < 20; ++k) {
    write_event(log, "SENSOR", sample(k), 100 + k);
    estimate_t e{};
    e.seq = k;
    e.f_i = 0.5 * k;
    e.state_len = 3;
    for (int i = 0; i < 12; ++i) e.state[i] = k + 0.01 * i;
    write_event(log, "ESTIMATE", e, 100 + k);
    if (damage && k == 5) write_event(log, "SENSOR", e, 100 + k);       // another type on SENSOR
    if (damage && k == 6) write_event(log, "MYSTERY", sample(k), 100);  // a channel lucid does not know...
    if (damage && k == 7)
      testing::write_raw_event(log, "NOT_LUCID", {0x78, 0x79, 0x7a, 0x78, 0x79, 0x7a, 0x78, 0x79, 0x7a},
                               100);  // ...and a foreign type
  }
  actuator_cmd_t c{};
  c.mode = actuator_cmd_t::MODE_FULL;
  write_event(log, "COMMAND", c, 200);
  return path;
}

TEST(Export, CsvHoldsExactlyWhatWasWritten) {
  const std::string log = write_log("export_csv.lcmlog", false);
  const std::string dir = ::testing::TempDir() + "/export_csv";
  testing::ChildProcess p(LUCID_EXE, {"export", log, "-o", dir}, ::testing::TempDir() + "/export_csv.out");
  ASSERT_EQ(p.wait(60.0), 0) << p.output();
  EXPECT_NE(p.output().find("42 of 42 events exported"), std::string::npos) << p.output();
  const auto t = tools::read_csv(dir + "/SENSOR.csv", "seq");
  ASSERT_EQ(t.rows(), 20U);
  EXPECT_EQ(t.columns.front(), "log_utime_us");
  for (int k = 0; k < 20; ++k) {
    const auto col = [&](const char* name) {
      return t.data[t.require({name}, "SENSOR.csv")][static_cast<std::size_t>(k)];
    };
    const sensor_sample_t s = sample(k);
    EXPECT_EQ(col("log_utime_us"), 100 + k);
    EXPECT_EQ(col("sample_utime"), static_cast<double>(s.sample_utime));
    EXPECT_EQ(col("f_r"), s.f_r);  // lossless
    EXPECT_EQ(col("x_r"), s.x_r);
    if (k != 3) {
      EXPECT_EQ(col("xdd_h"), s.xdd_h);
    }
    EXPECT_EQ(col("fresh"), k % 2);
  }
  const auto e = tools::read_csv(dir + "/ESTIMATE.csv", "seq");
  ASSERT_EQ(e.rows(), 20U);
  EXPECT_EQ(e.data[e.require({"state[11]"}, "ESTIMATE.csv")][4], 4.11);
  // A string with a quote and a comma stays one cell.
  const std::string info = testing::read_file(dir + "/RUN_INFO.csv");
  EXPECT_NE(info.find("\"test \"\"quoted\"\", with comma\""), std::string::npos) << info;
  EXPECT_NE(info.find("\"[robot]\nmass_kg = 2.0\n\""), std::string::npos) << info;
}

TEST(Export, MatHasOneVariablePerFieldInItsClass) {
  const std::string log = write_log("export_mat.lcmlog", false);
  const std::string out = ::testing::TempDir() + "/export.mat";
  testing::ChildProcess p(LUCID_EXE,
                          {"export", log, "-o", out, "--format", "mat", "--channel", "SENSOR|ESTIMATE|RUN_INFO"},
                          ::testing::TempDir() + "/export_mat.out");
  ASSERT_EQ(p.wait(60.0), 0) << p.output();
  mat_t* mat = Mat_Open(out.c_str(), MAT_ACC_RDONLY);
  ASSERT_NE(mat, nullptr);
  matvar_t* fr = Mat_VarRead(mat, "SENSOR_f_r");
  ASSERT_NE(fr, nullptr);
  EXPECT_EQ(fr->class_type, MAT_C_DOUBLE);
  EXPECT_EQ(fr->dims[0], 20U);
  EXPECT_EQ(fr->dims[1], 1U);
  for (int k = 0; k < 20; ++k) EXPECT_EQ(static_cast<const double*>(fr->data)[k], sample(k).f_r);
  Mat_VarFree(fr);
  matvar_t* seq = Mat_VarRead(mat, "SENSOR_seq");
  ASSERT_NE(seq, nullptr);
  EXPECT_EQ(seq->class_type, MAT_C_INT64);
  EXPECT_EQ(static_cast<const int64_t*>(seq->data)[19], 19);
  Mat_VarFree(seq);
  matvar_t* state = Mat_VarRead(mat, "ESTIMATE_state");  // 20 x 12, column-major
  ASSERT_NE(state, nullptr);
  EXPECT_EQ(state->dims[0], 20U);
  EXPECT_EQ(state->dims[1], 12U);
  EXPECT_EQ(static_cast<const double*>(state->data)[11 * 20 + 4], 4.11);
  Mat_VarFree(state);
  matvar_t* model = Mat_VarRead(mat, "ESTIMATE_state_len");
  ASSERT_NE(model, nullptr);
  EXPECT_EQ(model->class_type, MAT_C_INT8);
  EXPECT_EQ(static_cast<const int8_t*>(model->data)[0], 3);
  Mat_VarFree(model);
  matvar_t* toml = Mat_VarRead(mat, "RUN_INFO_config_toml");
  ASSERT_NE(toml, nullptr);
  EXPECT_EQ(toml->class_type, MAT_C_CELL);
  matvar_t* text = Mat_VarGetCell(toml, 0);
  ASSERT_NE(text, nullptr);
  EXPECT_EQ(std::string(static_cast<const char*>(text->data), text->dims[1]), "[robot]\nmass_kg = 2.0\n");
  Mat_VarFree(toml);
  EXPECT_EQ(Mat_VarRead(mat, "COMMAND_f_r"), nullptr);  // not selected by --channel
  Mat_Close(mat);
}

TEST(DecodedLog, EveryProblemIsNamedWithItsEventAndTheRestIsRead) {
  const std::string log = write_log("export_damaged.lcmlog", true);
  tools::DecodedLogReader r(log);
  tools::DecodedEvent e;
  int sensors = 0, estimates = 0;
  while (r.next(e)) {
    sensors += e.base_channel == "SENSOR" ? 1 : 0;
    estimates += e.base_channel == "ESTIMATE" ? 1 : 0;
  }
  EXPECT_EQ(sensors, 20);
  EXPECT_EQ(estimates, 20);
  EXPECT_EQ(r.channels().at("MYSTERY").decoded, 1);  // unknown name, known fingerprint: decoded
  std::ostringstream all;
  for (const auto& p : r.problems()) all << p << "\n";
  const std::string s = all.str();
  EXPECT_NE(s.find("RUN_INFO: the log was recorded with another lucid.estimate_t"), std::string::npos) << s;
  EXPECT_NE(s.find("on 'SENSOR': fingerprint"), std::string::npos) << s;
  EXPECT_NE(s.find("(it is lucid.estimate_t's): skipped"), std::string::npos) << s;
  EXPECT_NE(s.find("on 'NOT_LUCID': unknown channel"), std::string::npos) << s;
  // The event number of the wrong SENSOR event: run info, then per tick SENSOR + ESTIMATE.
  EXPECT_NE(s.find("event 13 "), std::string::npos) << s;
}

}  // namespace
}  // namespace lucid
