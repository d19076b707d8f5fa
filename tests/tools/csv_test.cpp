// SPDX-License-Identifier: MIT
#include "lucid/tools/csv.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "lucid/config/config.hpp"

namespace lucid::tools {
namespace {

std::string write(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(Csv, ReadsColumnsByNameWithAliases) {
  const auto t = read_csv(write("ok.csv", "t,x_r,v_r\n0,1,2\n0.001,3,4\n"));
  EXPECT_EQ(t.rows(), 2U);
  EXPECT_EQ(t.find({"xd_r", "v_r"}), 2);
  EXPECT_EQ(t.data[t.require({"x_r"}, "ok")][1], 3.0);
  EXPECT_EQ(t.skipped, 0U);
}

TEST(Csv, MissingColumnNamesItAndTheColumnsThere) {
  const auto t = read_csv(write("missing.csv", "t,x_r\n0,1\n"));
  try {
    (void)t.require({"f_i", "f_int"}, "missing.csv");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("missing column f_i or f_int (columns: t, x_r)"), std::string::npos)
        << e.what();
  }
}

TEST(Csv, BadRowsAreSkippedWithTheirLineNumbers) {
  const auto t = read_csv(write("bad.csv", "t,x\n0,1\n0.1,abc\n0.2\n0.15,5\n0.3,6\n0.25,9\n0.4,nan\n"));
  EXPECT_EQ(t.lines, (std::vector<std::size_t>{2, 5, 6, 8}));  // NaN is a valid "not available"
  EXPECT_EQ(t.skipped, 3U);
  ASSERT_EQ(t.problems.size(), 3U);
  EXPECT_NE(t.problems[0].find("bad.csv:3: column 2 'x': 'abc' is not a number"), std::string::npos) << t.problems[0];
  EXPECT_NE(t.problems[1].find(":4: has 1 fields, the header has 2"), std::string::npos) << t.problems[1];
  EXPECT_NE(t.problems[2].find(":7: time 0.25 does not increase"), std::string::npos) << t.problems[2];
  EXPECT_TRUE(std::isnan(t.data[1].back()));
}

/// t = 0.001 k for k < rows; `bad` rows get the time `bad_t`.
std::string recording(const std::string& name, int rows, const std::vector<std::pair<int, std::string>>& bad) {
  std::string text = "t,x\n";
  for (int k = 0; k < rows; ++k) {
    std::string t = std::to_string(0.001 * k);
    for (const auto& [row, value] : bad) {
      if (row == k) t = value;
    }
    text += t + "," + std::to_string(k) + "\n";
  }
  return write(name, text);
}

TEST(Csv, OneBadTimestampIsAnOutlierAndTheRowsAfterItLoad) {
  // Before: the row with t = 1e9 was kept and every row after it was skipped.
  const auto t = read_csv(recording("outlier.csv", 1000, {{500, "1e9"}}));
  ASSERT_EQ(t.rows(), 999U);
  EXPECT_EQ(t.skipped, 1U);
  EXPECT_EQ(t.outliers, 1U);
  EXPECT_EQ(t.data[1][499], 499.0);
  EXPECT_EQ(t.data[1][500], 501.0);  // the row after the outlier
  EXPECT_EQ(t.data[1].back(), 999.0);
  ASSERT_EQ(t.problems.size(), 1U);
  EXPECT_NE(t.problems[0].find("outlier.csv:502: time 1e+09 is an outlier"), std::string::npos) << t.problems[0];
  EXPECT_NE(t.problems[0].find("after line 501, and line 503 is earlier again"), std::string::npos) << t.problems[0];
}

TEST(Csv, AnOutlierInTheFirstOrLastRowAndABackwardTimeAreSkipped) {
  const auto t = read_csv(recording("ends.csv", 100, {{0, "1e9"}, {40, "-3"}, {99, "1e9"}}));
  EXPECT_EQ(t.rows(), 97U);
  EXPECT_EQ(t.outliers, 3U);
  EXPECT_EQ(t.lines.front(), 3U);
  EXPECT_EQ(t.data[1][39], 41.0);
  EXPECT_EQ(t.data[1].back(), 98.0);
}

TEST(Csv, AGapInTheRecordingIsNotAnOutlier) {
  std::string text = "t,x\n";
  for (int k = 0; k < 100; ++k) text += std::to_string(0.001 * k) + ",1\n";
  for (int k = 0; k < 100; ++k) text += std::to_string(5.0 + 0.001 * k) + ",2\n";  // a 5 s pause
  const auto t = read_csv(write("gap.csv", text));
  EXPECT_EQ(t.rows(), 200U);
  EXPECT_EQ(t.skipped, 0U);
}

TEST(Csv, NonFiniteAndNonNumericCellsAreNamedByLineAndColumn) {
  const auto t = read_csv(write("cells.csv", "t,x,y\n0,1,2\n0.001,inf,2\nnan,1,2\n0.003,1,x1\n0.004,nan,2\n"));
  EXPECT_EQ(t.lines, (std::vector<std::size_t>{2, 6}));  // NaN in a data column: "not available"
  ASSERT_EQ(t.problems.size(), 3U);
  EXPECT_NE(t.problems[0].find("cells.csv:3: column 2 'x': 'inf' is not a finite number"), std::string::npos)
      << t.problems[0];
  EXPECT_NE(t.problems[1].find("cells.csv:4: column 1 't': 'nan' is not a finite number (the time must be)"),
            std::string::npos)
      << t.problems[1];
  EXPECT_NE(t.problems[2].find("cells.csv:5: column 3 'y': 'x1' is not a number"), std::string::npos) << t.problems[2];
}

TEST(Csv, SubnormalCellsLoadAndAnOverflowIsNotANumber) {
  // A subnormal reads as itself, so that what write_csv writes reads back (tests/fuzz found a
  // hex subnormal taken and its decimal form refused).
  const auto t = read_csv(write("tiny.csv", "t,x\n0,4.9406564584124654e-324\n0.001,0x1p-1074\n0.002,1e400\n"));
  EXPECT_EQ(t.lines, (std::vector<std::size_t>{2, 3}));
  ASSERT_EQ(t.rows(), 2U);
  EXPECT_EQ(t.data[1][0], std::numeric_limits<double>::denorm_min());
  EXPECT_EQ(t.data[1][1], std::numeric_limits<double>::denorm_min());
  ASSERT_EQ(t.problems.size(), 1U);
  EXPECT_NE(t.problems[0].find("tiny.csv:4: column 2 'x': '1e400' is not a number"), std::string::npos)
      << t.problems[0];
}

TEST(Csv, HeaderProblemsAreErrors) {
  EXPECT_THROW((void)read_csv(write("empty.csv", "")), ConfigError);
  EXPECT_THROW((void)read_csv(write("dup.csv", "t,x,x\n0,1,2\n")), ConfigError);
  EXPECT_THROW((void)read_csv("/nonexistent/file.csv"), ConfigError);
}

TEST(Csv, WritesWhatItReads) {
  CsvTable t = read_csv(write("round.csv", "t,a\n0,1.25\n1,-3e-7\n"));
  const std::string out = ::testing::TempDir() + "/round_out.csv";
  write_csv(out, t);
  const auto back = read_csv(out);
  EXPECT_EQ(back.columns, t.columns);
  EXPECT_EQ(back.data, t.data);
}

}  // namespace
}  // namespace lucid::tools

namespace lucid::tools {
namespace {

TEST(Csv, Ic2dRecordingsLoadAsTheyAre) {
  // ../shared is for development and CI only: without it this test reports SKIPPED, not passed.
  const std::string dir = std::string(LUCID_SOURCE_DIR) + "/../shared/data/ic2d";
  std::ifstream probe(dir + "/spring2k_1.csv");
  if (!probe) GTEST_SKIP() << "no IC2D data at " << dir;
  for (const char* name : {"spring2k_1.csv", "spring5k_1.csv", "spring10k_1.csv", "spring20k_1.csv"}) {
    const auto t = read_csv(dir + "/" + name);
    EXPECT_EQ(t.skipped, 0U) << name;
    EXPECT_GT(t.rows(), 40000U) << name;
    for (const auto& column : {"t", "x_r", "v_r", "a_r", "x_h", "v_h", "a_h", "f_r", "f_int"}) {
      EXPECT_GE(t.find({column}), 0) << name << " " << column;
    }
  }
}

}  // namespace
}  // namespace lucid::tools
