// SPDX-License-Identifier: MIT
// The LCM log reader and `lucid estimate LOG` on logs written by LCM's own lcm::LogFile (an
// independent writer): the estimates equal the in-process estimator on the same samples, and
// damaged logs (bad sync word, cut last event, a wrong type on SENSOR) are reported with their
// position while every valid event is still read.
#include "lucid/tools/lcm_log.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <lucid/sim_truth_t.hpp>
#include <vector>

#include "lucid/config/config.hpp"
#include "lucid/estimator/any_estimator.hpp"
#include "lucid/plant_sim/sample_message.hpp"
#include "lucid/plant_sim/sim_setup.hpp"
#include "lucid/tools/csv.hpp"
#include "testing/lcm_log_file.hpp"
#include "testing/process.hpp"

namespace lucid {
namespace {

using testing::write_event;

struct Written {
  std::string path;
  std::vector<sensor_sample_t> samples;
  std::vector<double> truth;
};

Written write_log(const std::string& name, int ticks) {
  Written w;
  w.path = ::testing::TempDir() + "/" + name;
  SystemConfig c;
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  lcm::LogFile log(w.path, "w");
  EXPECT_TRUE(log.good());
  for (int k = 0; k < ticks; ++k) {
    const auto m = sim.measure();
    const auto t = sim.truth();
    sensor_sample_t s{};
    s.utime = s.sample_utime = 1000000 + k * 200;
    s.seq = k;
    plant_sim::fill_sample(m, s);
    write_event(log, "SENSOR", s, s.utime);
    if (k == 10) write_event(log, "SENSOR", s, s.utime);  // a lockstep retry: a duplicate
    sim_truth_t tr{};
    tr.seq = k;
    tr.f_i = t.out.f_i;
    write_event(log, "SIM_TRUTH", tr, s.utime);
    if (k % 1000 == 0) write_event(log, "SOMETHING_ELSE", tr, s.utime);
    w.samples.push_back(s);
    w.truth.push_back(t.out.f_i);
    sim.advance(10.0 * std::sin(0.01 * k));
  }
  return w;
}

TEST(LcmLog, EstimateOverALogEqualsTheInProcessEstimator) {
  const auto w = write_log("estimate.lcmlog", 5000);
  const std::string out = ::testing::TempDir() + "/estimate_log.csv";
  testing::ChildProcess p(LUCID_EXE,
                          {"estimate", w.path, "--calibration", LUCID_SOURCE_DIR "/config/bench.toml", "-o", out},
                          ::testing::TempDir() + "/estimate_log.log");
  ASSERT_EQ(p.wait(60.0), 0) << p.output();
  EXPECT_NE(p.output().find("5000 samples (0 lost, 1 duplicates)"), std::string::npos) << p.output();
  EXPECT_NE(p.output().find("SOMETHING_ELSE(5)"), std::string::npos) << p.output();
  const auto t = tools::read_csv(out);
  ASSERT_EQ(t.rows(), 5000U);
  SystemConfig c;
  const auto est = estimator::make_estimator(c);
  estimator::AnyOutput o{};
  const auto& f_est = t.data[t.require({"f_i_est"}, out)];
  const auto& f_true = t.data[t.require({"f_i_true"}, out)];
  for (std::size_t k = 0; k < w.samples.size(); ++k) {
    const auto& s = w.samples[k];
    est->step({s.x_r, s.xd_r, s.xdd_r, s.f_r, s.x_h, s.xd_h, s.xdd_h, s.f_i, static_cast<uint32_t>(s.valid),
               static_cast<uint32_t>(s.fresh)},
              1, o);
    ASSERT_NEAR(f_est[k], o.f_i, 1e-12 * (1.0 + std::fabs(o.f_i))) << k;  // the CSV is lossless (%.17g)
    ASSERT_NEAR(f_true[k], w.truth[k], 1e-12 * (1.0 + std::fabs(w.truth[k]))) << k;
  }
}

std::vector<char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(LcmLog, DamagedLogsAreReportedWithTheirPositionAndTheRestIsRead) {
  const auto w = write_log("damaged.lcmlog", 300);
  std::vector<char> bytes = read_bytes(w.path);
  tools::LogReader clean(w.path);
  tools::LogEvent ev;
  std::vector<int64_t> offsets;
  while (clean.next(ev)) offsets.push_back(ev.offset);
  ASSERT_TRUE(clean.problems().empty());
  const auto total = static_cast<int64_t>(offsets.size());
  // Break the sync word of event 100 and cut the last event in half.
  bytes[static_cast<std::size_t>(offsets[100])] = 0x00;
  const auto cut = static_cast<std::size_t>(offsets.back() + 20);
  bytes.resize(cut);
  const std::string damaged = ::testing::TempDir() + "/damaged_cut.lcmlog";
  std::ofstream(damaged, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  tools::LogReader r(damaged);
  int64_t n = 0;
  while (r.next(ev)) ++n;
  EXPECT_EQ(n, total - 2);  // event 100 and the cut last one
  ASSERT_EQ(r.problems().size(), 2U);
  EXPECT_NE(r.problems()[0].find("byte " + std::to_string(offsets[100]) + ": bad sync word"), std::string::npos)
      << r.problems()[0];
  EXPECT_NE(r.problems()[1].find("cut"), std::string::npos) << r.problems()[1];
}

TEST(LcmLog, AWrongTypeOnSensorIsNamedAndSkipped) {
  const std::string path = ::testing::TempDir() + "/wrongtype.lcmlog";
  {
    lcm::LogFile log(path, "w");
    SystemConfig c;
    plant_sim::Simulation sim(plant_sim::simulation_params(c));
    for (int k = 0; k < 100; ++k) {
      const auto m = sim.measure();
      sensor_sample_t s{};
      s.seq = k;
      s.sample_utime = 1000 + k;
      s.x_r = m.x_r;
      s.valid = s.fresh = static_cast<int32_t>(m.valid);
      if (k == 50) {
        estimate_t wrong{};
        write_event(log, "SENSOR", wrong, 0);  // another type's fingerprint
      }
      write_event(log, "SENSOR", s, 0);
      sim.advance(0.0);
    }
  }
  const std::string out = ::testing::TempDir() + "/wrongtype.csv";
  testing::ChildProcess p(LUCID_EXE,
                          {"estimate", path, "--calibration", LUCID_SOURCE_DIR "/config/bench.toml", "-o", out},
                          ::testing::TempDir() + "/wrongtype.log");
  ASSERT_EQ(p.wait(60.0), 0) << p.output();
  EXPECT_NE(p.output().find("SENSOR does not decode as lucid.sensor_sample_t"), std::string::npos) << p.output();
  EXPECT_EQ(tools::read_csv(out).rows(), 100U);
}

}  // namespace
}  // namespace lucid
