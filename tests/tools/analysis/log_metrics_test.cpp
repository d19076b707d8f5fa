// SPDX-License-Identifier: MIT
// The run metrics against hand-computed values on runs built by hand, and on a log written with
// LCM's own log writer (independent of lucid's reader).
#include "lucid/analysis/log_metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <lcm/lcm-cpp.hpp>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <lucid/sim_truth_t.hpp>

#include "lucid/config/config.hpp"
#include "testing/lcm_log_file.hpp"

namespace lucid::analysis {
namespace {

/// Ten samples 0.1 s apart: truth f_i = seq, the estimate 0.1 N high from seq 5 on.
RunLog hand_run(double force_scale) {
  RunLog d;
  d.path = "run.lcmlog";
  d.estimate_channel = "ESTIMATE";
  d.sim_truth = true;
  d.period_us = 1e5;
  for (int64_t seq = 0; seq < 10; ++seq) {
    d.truth_f_i[seq] = force_scale * static_cast<double>(seq);
    d.truth_f_h[seq] = 1.0;
    d.sample_time_s[seq] = 0.1 * static_cast<double>(seq);
    d.sensor_ts_us[seq] = 1000.0 * static_cast<double>(seq);
    if (seq >= 5) d.estimate[seq] = d.truth_f_i[seq] + 0.1;
    if (seq % 2 == 0) d.command_ts_us[seq] = d.sensor_ts_us[seq] + (seq == 4 ? 2e5 : 50.0);
  }
  return d;
}

double value(const MetricsReport& r, const std::string& key) {
  const auto& v = r.values();
  if (!v.contains(key)) {
    ADD_FAILURE() << "no key " << key;
    return std::nan("");
  }
  return v.at(key).is_null() ? std::nan("") : v.at(key).get<double>();
}

TEST(LogMetrics, ScoresAHandBuiltRun) {
  const RunLog run = hand_run(1.0);
  const RunLog passive = hand_run(2.0);
  MetricsOptions o;
  o.from_s = 0.5;
  MetricsReport r;
  ASSERT_TRUE(log_metrics(run, &passive, o, r));
  EXPECT_EQ(value(r, "estimate_samples"), 5);
  EXPECT_NEAR(value(r, "estimate_rmse_n"), 0.1, 1e-12);
  EXPECT_NEAR(value(r, "estimate_bias_n"), 0.1, 1e-12);
  // RMS of 5..9 (from 0.5 s on), and twice that passive: the ratio is 1/2.
  const double rms = std::sqrt((25.0 + 36.0 + 49.0 + 64.0 + 81.0) / 5.0);
  EXPECT_NEAR(value(r, "rms_f_i_n"), rms, 1e-12);
  EXPECT_NEAR(value(r, "passive_rms_f_i_n"), 2.0 * rms, 1e-12);
  EXPECT_NEAR(value(r, "transparency_ratio"), 0.5, 1e-12);
  // Commands for even seqs: 5 of them, one 200 ms late against the 100 ms recorded period.
  EXPECT_EQ(value(r, "samples_without_command"), 5);
  EXPECT_EQ(value(r, "samples_without_estimate"), 5);
  EXPECT_EQ(value(r, "latency_samples"), 5);
  EXPECT_EQ(value(r, "deadline_us"), 1e5);
  EXPECT_EQ(value(r, "deadline_misses"), 1);
  EXPECT_EQ(value(r, "latency_us_max"), 2e5);
  EXPECT_EQ(r.rows().front().first, "input");
  EXPECT_EQ(r.rows().size(), r.values().size());
}

TEST(LogMetrics, NothingToScoreIsSaidAndNonFiniteIsNull) {
  RunLog empty;
  MetricsReport r;
  EXPECT_FALSE(log_metrics(empty, nullptr, MetricsOptions{}, r));
  EXPECT_TRUE(r.values().at("estimate_rmse_n").is_null());
  for (const auto& [key, text] : r.rows()) {
    if (key == "estimate_rmse_n") {
      EXPECT_EQ(text, "null");
    }
  }
}

TEST(LogMetrics, ACsvScoresAgainstItsTruthColumn) {
  tools::CsvTable t;
  t.columns = {"t", "f_int", "f_i_est"};
  t.data = {{0.0, 0.25, 0.5, 0.75, 1.0}, {1, 2, 3, 4, 5}, {9, 9, 3.5, 3.5, std::nan("")}};
  t.lines = {2, 3, 4, 5, 6};
  MetricsReport r;
  ASSERT_TRUE(csv_metrics(t, "a.csv", 0.5, r));
  EXPECT_EQ(value(r, "estimate_samples"), 2);  // from 0.5 s, the NaN row skipped
  EXPECT_NEAR(value(r, "estimate_mae_n"), 0.5, 1e-12);
  EXPECT_NEAR(value(r, "estimate_bias_n"), 0.0, 1e-12);
  EXPECT_EQ(r.values().at("truth"), "f_int");
  t.columns[1] = "other";
  EXPECT_THROW((void)csv_metrics(t, "a.csv", 0.5, r), ConfigError);
}

TEST(LogMetrics, ReadsALogWrittenByLcm) {
  const std::string path = ::testing::TempDir() + "/log_metrics_test.lcmlog";
  {
    lcm::LogFile log(path, "w");
    ASSERT_TRUE(log.good());
    for (int64_t seq = 1; seq <= 20; ++seq) {
      const int64_t ts = 1000000 + 200 * seq;
      sensor_sample_t s{};
      s.seq = seq;
      s.stream_id = 7;
      s.valid = sensor_sample_t::F_I;
      s.f_i = static_cast<double>(seq);
      testing::write_event(log, "SENSOR", s, ts);
      if (seq == 3) testing::write_event(log, "SENSOR", s, ts + 1);  // a duplicate
      if (seq == 9) continue;                                        // no estimate, no command
      estimate_t e{};
      e.seq = seq;
      e.f_i = s.f_i + 0.5;
      testing::write_event(log, "ESTIMATE", e, ts + 20);
      actuator_cmd_t c{};
      c.seq = seq;
      testing::write_event(log, "COMMAND", c, ts + 60);
    }
  }
  const RunLog d = read_run_log(path, "", "ESTIMATE");
  EXPECT_FALSE(d.sim_truth);
  EXPECT_EQ(d.load_cell.size(), 20U);
  EXPECT_EQ(d.estimate.size(), 19U);
  EXPECT_EQ(d.seqs.at("SENSOR").duplicates, 1);
  EXPECT_EQ(d.seqs.at("ESTIMATE").seen.size(), 19U);
  MetricsOptions o;
  o.from_s = 0.0;
  MetricsReport r;
  ASSERT_TRUE(log_metrics(d, nullptr, o, r));
  EXPECT_EQ(r.values().at("truth"), "load cell (SENSOR f_i)");
  EXPECT_NEAR(value(r, "estimate_rmse_n"), 0.5, 1e-12);
  EXPECT_EQ(value(r, "seq_ESTIMATE_lost"), 1);
  EXPECT_EQ(value(r, "samples_without_command"), 1);
  EXPECT_EQ(value(r, "latency_us_p50"), 60);
  EXPECT_EQ(value(r, "deadline_us"), 200);  // no run record: the bench's 5 kHz
  EXPECT_EQ(value(r, "deadline_misses"), 0);
}

}  // namespace
}  // namespace lucid::analysis
