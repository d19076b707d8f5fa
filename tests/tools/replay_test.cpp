// SPDX-License-Identifier: MIT
// `lucid replay` on CSVs (against the in-process estimator), `lucid metrics` on a log whose
// errors and latencies are known by construction, and bad input through replay, metrics and
// export: damaged logs, missing and extra CSV columns, rows out of time order.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <lucid/sim_truth_t.hpp>
#include <vector>

#include "lucid/config/config.hpp"
#include "lucid/estimator/any_estimator.hpp"
#include "lucid/plant_sim/sim_setup.hpp"
#include "lucid/tools/csv.hpp"
#include "lucid/tools/lcm_log.hpp"
#include "testing/process.hpp"

namespace lucid {
namespace {

std::string tmp(const std::string& name) { return ::testing::TempDir() + "/" + name; }

/// A CSV of a simulated passive run: t, every sensor column, fresh, an extra column.
std::vector<estimator::bench::Sample<double>> write_csv(const std::string& path, int rows, bool extra) {
  SystemConfig c;
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  std::ofstream out(path);
  out << "t,x_r,xd_r,xdd_r,f_r,x_h,xd_h,xdd_h,fresh" << (extra ? ",temperature_c" : "") << "\n";
  out.precision(17);
  std::vector<estimator::bench::Sample<double>> samples;
  for (int k = 0; k < rows; ++k) {
    const auto m = sim.measure();
    out << k * 2e-4 << "," << m.x_r << "," << m.xd_r << "," << m.xdd_r << "," << m.f_r << "," << m.x_h << "," << m.xd_h
        << "," << m.xdd_h << "," << m.fresh << (extra ? ",21.5" : "") << "\n";
    samples.push_back({m.x_r, m.xd_r, m.xdd_r, m.f_r, m.x_h, m.xd_h, m.xdd_h, 0.0, 0x7FU, m.fresh & 0x7FU});
    sim.advance(0.0);
  }
  return samples;
}

TEST(ReplayCsv, EqualsTheInProcessEstimatorAndKeepsExtraColumns) {
  const std::string in = tmp("replay_in.csv"), out = tmp("replay_out.csv");
  const auto samples = write_csv(in, 3000, true);
  testing::ChildProcess p(LUCID_EXE, {"replay", in, "-o", out}, tmp("replay_csv.out"));
  ASSERT_EQ(p.wait(60.0), 0) << p.output();
  EXPECT_NE(p.output().find("columns copied but not used by the estimator: temperature_c"), std::string::npos)
      << p.output();
  const auto t = tools::read_csv(out);
  ASSERT_EQ(t.rows(), 3000U);
  const auto& f = t.data[t.require({"f_i_est"}, out)];
  const auto& extra = t.data[t.require({"temperature_c"}, out)];
  SystemConfig c;
  const auto est = estimator::make_estimator(c);
  estimator::AnyOutput o{};
  for (std::size_t k = 0; k < samples.size(); ++k) {
    est->step(samples[k], 1, o);
    ASSERT_NEAR(f[k], o.f_i, 1e-9 * (1 + std::fabs(o.f_i))) << k;  // CSV text round trip of the inputs
    ASSERT_EQ(extra[k], 21.5);
  }
}

TEST(ReplayCsv, BadRowsAreNamedByLineAndAMissingColumnIsAnError) {
  const std::string in = tmp("replay_bad.csv");
  write_csv(in, 200, false);
  {
    std::ofstream app(in, std::ios::app);
    app << "0.01,1,2\n";                  // line 202: too few fields
    app << "0.0001,0,0,0,0,0,0,0,127\n";  // line 203: time goes back
    app << "0.05,abc,0,0,0,0,0,0,127\n";  // line 204: not a number
  }
  testing::ChildProcess p(LUCID_EXE, {"replay", in, "-o", tmp("replay_bad_out.csv")}, tmp("replay_bad.out"));
  ASSERT_EQ(p.wait(60.0), 0) << p.output();
  EXPECT_NE(p.output().find("replay_bad.csv:202: has 3 fields, the header has 9"), std::string::npos) << p.output();
  EXPECT_NE(p.output().find("replay_bad.csv:203: time 0.0001 does not increase"), std::string::npos) << p.output();
  EXPECT_NE(p.output().find("replay_bad.csv:204: column 2 'x_r': 'abc' is not a number"), std::string::npos)
      << p.output();
  EXPECT_EQ(tools::read_csv(tmp("replay_bad_out.csv")).rows(), 200U);
  {
    std::ofstream bad(tmp("replay_nox.csv"));
    bad << "t,f_r\n0,1\n0.0002,2\n";
  }
  testing::ChildProcess q(LUCID_EXE, {"replay", tmp("replay_nox.csv")}, tmp("replay_nox.out"));
  EXPECT_EQ(q.wait(60.0), 2);
  EXPECT_NE(q.output().find("missing column x_r (columns: t, f_r)"), std::string::npos) << q.output();
}

template <class Msg>
void put(tools::LogWriter& w, int64_t ts, const std::string& channel, const Msg& m) {
  w.write_message(ts, channel, m);
}

/// 1000 ticks: estimate = truth + (+0.3 | -0.1) alternating, command 50 + 100*(k%4) us after
/// the sample on the log clock; seq 500 is lost on every channel.
std::string write_known_log(const std::string& path) {
  tools::LogWriter w(path);
  for (int k = 0; k < 1000; ++k) {
    if (k == 500) continue;
    const int64_t ts = 1'000'000 + 200LL * k;
    sensor_sample_t s{};
    s.seq = k;
    s.stream_id = 1;  // every producer names its stream: the replay, like the estimator, refuses id 0
    s.valid = 0x7f;
    put(w, ts, "SENSOR", s);
    sim_truth_t t{};
    t.seq = k;
    t.f_i = std::sin(0.01 * k);
    t.f_h = 2.0;
    put(w, ts, "SIM_TRUTH", t);
    estimate_t e{};
    e.seq = k;
    e.f_i = t.f_i + (k % 2 == 0 ? 0.3 : -0.1);
    put(w, ts + 10, "ESTIMATE", e);
    actuator_cmd_t c{};
    c.seq = k;
    put(w, ts + 50 + 100 * (k % 4), "COMMAND", c);
  }
  w.close();
  return path;
}

TEST(Metrics, KnownErrorsAndLatencies) {
  const std::string log = write_known_log(tmp("metrics_known.lcmlog"));
  const std::string json = tmp("metrics_known.json");
  testing::ChildProcess p(LUCID_EXE, {"metrics", log, "--from-s", "0", "--json", json}, tmp("metrics_known.out"));
  ASSERT_EQ(p.wait(60.0), 0) << p.output();
  const std::string m = testing::read_file(json);
  const auto num = [&](const char* k) { return testing::json_number(m, k); };
  // 999 samples: 500 with +0.3 (even k, 500 excluded), 499 with -0.1.
  EXPECT_EQ(num("estimate_samples"), 999.0);
  EXPECT_NEAR(num("estimate_rmse_n"), std::sqrt((499 * 0.09 + 500 * 0.01) / 999.0), 1e-9) << m;
  EXPECT_NEAR(num("estimate_mae_n"), (499 * 0.3 + 500 * 0.1) / 999.0, 1e-9);
  EXPECT_NEAR(num("estimate_bias_n"), (499 * 0.3 - 500 * 0.1) / 999.0, 1e-9);
  EXPECT_NEAR(num("estimate_max_abs_error_n"), 0.3, 1e-12);
  EXPECT_NEAR(num("rms_f_h_n"), 2.0, 1e-12);
  EXPECT_EQ(num("seq_SENSOR_lost"), 1.0);
  EXPECT_EQ(num("seq_COMMAND_lost"), 1.0);
  EXPECT_EQ(num("samples_without_command"), 0.0);
  // Latencies 50, 150, 250, 350 us for k % 4 = 0..3 (k = 500, a 50, is lost: 249 of those, 250
  // of each other); nearest-rank p50 of 999 is the 500th: 250 us. Deadline 200 us (no run
  // record): k % 4 in {2, 3} miss, 500 samples.
  EXPECT_EQ(num("latency_samples"), 999.0);
  EXPECT_EQ(num("latency_us_p50"), 250.0) << m;
  EXPECT_EQ(num("latency_us_p90"), 350.0) << m;
  EXPECT_EQ(num("latency_us_max"), 350.0);
  EXPECT_EQ(num("deadline_misses"), 500.0);
  // With the estimate channel absent: a clear zero, not a crash.
  testing::ChildProcess q(LUCID_EXE, {"metrics", log, "--estimate-channel", "NOPE", "--json", "-"},
                          tmp("metrics_nope.out"));
  ASSERT_EQ(q.wait(60.0), 0) << q.output();
  EXPECT_EQ(testing::json_number(q.output(), "estimate_samples"), 0.0) << q.output();
}

TEST(BadInput, ADamagedLogIsReportedByPositionAndTheRestIsUsed) {
  const std::string clean = write_known_log(tmp("damaged_src.lcmlog"));
  std::ifstream in(clean, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  tools::LogReader r(clean);
  tools::LogEvent ev;
  std::vector<int64_t> offsets;
  while (r.next(ev)) offsets.push_back(ev.offset);
  bytes[static_cast<std::size_t>(offsets[40])] = 0x11;          // event 40 (a SENSOR): bad sync word
  bytes.resize(static_cast<std::size_t>(offsets.back() + 30));  // the last event cut
  const std::string damaged = tmp("damaged.lcmlog");
  std::ofstream(damaged, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  const std::string at = "byte " + std::to_string(offsets[40]) + ": bad sync word";
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"replay", damaged, "-o", tmp("damaged_replay.lcmlog")},
        std::vector<std::string>{"metrics", damaged},
        std::vector<std::string>{"export", damaged, "-o", tmp("damaged_x")}}) {
    testing::ChildProcess p(LUCID_EXE, args, tmp("damaged_" + args[0] + ".out"));
    ASSERT_EQ(p.wait(60.0), 0) << args[0] << "\n" << p.output();
    EXPECT_NE(p.output().find(at), std::string::npos) << args[0] << "\n" << p.output();
    EXPECT_NE(p.output().find("is cut off by the end of the file"), std::string::npos) << args[0] << "\n" << p.output();
  }
  const auto sensor = tools::read_csv(tmp("damaged_x") + "/SENSOR.csv", "seq");
  EXPECT_EQ(sensor.rows(), 998U);  // 999 written, event 40 lost to the damage
}

}  // namespace
}  // namespace lucid
