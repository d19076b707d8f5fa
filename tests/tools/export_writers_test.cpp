// SPDX-License-Identifier: MIT
// The export writers directly (no executable): a log written with the generated C++ types,
// decoded by the schema reader, through CsvExport and MatExport; the CSV read back by the CSV
// reader and the MAT file by libmatio hold exactly the values written.
#include "lucid/tools/export_writers.hpp"

#include <gtest/gtest.h>
#include <matio.h>

#include <cmath>
#include <filesystem>
#include <lcm/lcm-cpp.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <string>

#include "lucid/tools/csv.hpp"
#include "lucid/tools/decoded_log.hpp"
#include "testing/lcm_log_file.hpp"

namespace lucid::tools {
namespace {

std::string log_of_samples(const std::string& name, int n) {
  const std::string path = ::testing::TempDir() + "/" + name;
  lcm::LogFile log(path, "w");
  for (int k = 0; k < n; ++k) {
    sensor_sample_t s{};
    s.seq = 100 + k;
    s.x_r = 0.25 * k;
    s.f_r = -1.5 * k;
    testing::write_event(log, "SENSOR", s, 5000 + 200 * k);
  }
  return path;
}

TEST(ExportWriters, CsvHoldsEveryFieldOfEveryMessage) {
  const std::string log = log_of_samples("export_writers.lcmlog", 5);
  const std::string dir = ::testing::TempDir() + "/export_writers_csv";
  std::filesystem::remove_all(dir);
  CsvExport csv(dir);
  DecodedLogReader r(log);
  DecodedEvent e;
  while (r.next(e)) csv.add(e);
  csv.close();
  ASSERT_EQ(csv.paths(), std::vector<std::string>{dir + "/SENSOR.csv"});
  const CsvTable t = read_csv(dir + "/SENSOR.csv");
  ASSERT_EQ(t.rows(), 5U);
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_EQ(t.data[t.require({"log_utime_us"}, "csv")][k], 5000.0 + 200.0 * static_cast<double>(k));
    EXPECT_EQ(t.data[t.require({"seq"}, "csv")][k], 100.0 + static_cast<double>(k));
    EXPECT_EQ(t.data[t.require({"x_r"}, "csv")][k], 0.25 * static_cast<double>(k));
    EXPECT_EQ(t.data[t.require({"f_r"}, "csv")][k], -1.5 * static_cast<double>(k));
  }
}

TEST(ExportWriters, MatHoldsEveryFieldInItsOwnClass) {
  const std::string log = log_of_samples("export_writers_mat.lcmlog", 7);
  const std::string path = ::testing::TempDir() + "/export_writers.mat";
  MatExport mat;
  DecodedLogReader r(log);
  DecodedEvent e;
  while (r.next(e)) mat.add(e);
  mat.write(path);
  mat_t* f = Mat_Open(path.c_str(), MAT_ACC_RDONLY);
  ASSERT_NE(f, nullptr);
  matvar_t* seq = Mat_VarRead(f, "SENSOR_seq");
  matvar_t* x_r = Mat_VarRead(f, "SENSOR_x_r");
  ASSERT_NE(seq, nullptr);
  ASSERT_NE(x_r, nullptr);
  EXPECT_EQ(seq->class_type, MAT_C_INT64);
  EXPECT_EQ(x_r->class_type, MAT_C_DOUBLE);
  ASSERT_EQ(seq->dims[0], 7U);
  for (int k = 0; k < 7; ++k) {
    EXPECT_EQ(static_cast<const int64_t*>(seq->data)[k], 100 + k);
    EXPECT_EQ(static_cast<const double*>(x_r->data)[k], 0.25 * k);
  }
  Mat_VarFree(seq);
  Mat_VarFree(x_r);
  Mat_Close(f);
}

}  // namespace
}  // namespace lucid::tools
