// SPDX-License-Identifier: MIT
// The change indicator (scripts/golden): the committed recording tests/data/golden/input.csv
// through the estimator and the controller (`lucid replay --controller` with the committed
// configuration) must reproduce the committed tests/data/golden/expected.csv. Tolerance per
// value: 1e-9 x (1 + |expected|), room for another compiler's rounding only; a real numerical
// change of the estimator, the supervisor or the law fails here and shows as a diff of
// expected.csv when it is regenerated on purpose (scripts/golden --update).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "lucid/tools/csv.hpp"
#include "testing/process.hpp"

namespace lucid {
namespace {

constexpr double kRelativeTolerance = 1e-9;

TEST(Golden, ReplayReproducesTheCommittedOutput) {
  const std::string dir = LUCID_SOURCE_DIR "/tests/data/golden";
  const std::string actual_path = ::testing::TempDir() + "/golden_actual.csv";
  testing::ChildProcess p(
      LUCID_EXE, {"replay", dir + "/input.csv", "--controller", "--config", dir + "/config.toml", "-o", actual_path},
      ::testing::TempDir() + "/golden.out");
  ASSERT_EQ(p.wait(60.0), 0) << p.output();
  const tools::CsvTable expected = tools::read_csv(dir + "/expected.csv");
  const tools::CsvTable actual = tools::read_csv(actual_path);
  ASSERT_EQ(actual.columns, expected.columns) << "the output columns changed";
  ASSERT_EQ(actual.rows(), expected.rows());
  ASSERT_EQ(expected.rows(), 2000U);
  ASSERT_EQ(expected.skipped, 0U);
  int mismatches = 0;
  for (std::size_t c = 0; c < expected.columns.size(); ++c) {
    double worst = 0.0;
    for (std::size_t r = 0; r < expected.rows(); ++r) {
      const double e = expected.data[c][r], a = actual.data[c][r];
      if (std::isnan(e) && std::isnan(a)) continue;
      const double d = std::fabs(a - e);
      worst = std::max(worst, d);
      if (!(d <= kRelativeTolerance * (1.0 + std::fabs(e))) && ++mismatches <= 10) {
        ADD_FAILURE() << "row " << r << " (line " << expected.lines[r] << "), column " << expected.columns[c]
                      << ": expected " << e << ", got " << a;
      }
    }
    if (worst > 0) std::printf("golden: %s differs by at most %.3g\n", expected.columns[c].c_str(), worst);
  }
  EXPECT_EQ(mismatches, 0) << "numbers changed: if on purpose, run scripts/golden --update and review the diff";
  // The recording exercises what it should: the controller runs and commands force.
  const auto& mode = expected.data[expected.require({"mode"}, "expected.csv")];
  const auto& f_r = expected.data[expected.require({"f_r_cmd"}, "expected.csv")];
  EXPECT_EQ(mode.back(), 4.0);  // MODE_FULL
  double peak = 0;
  for (const double f : f_r) peak = std::max(peak, std::fabs(f));
  EXPECT_GT(peak, 1.0);
}

}  // namespace
}  // namespace lucid
