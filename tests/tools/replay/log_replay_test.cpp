// SPDX-License-Identifier: MIT
// The pieces of `lucid replay` and `lucid estimate` on logs, without the executable: offline
// estimation over a log written by LCM's own writer, the republisher on an in-memory bus, where
// the replay's configuration and output come from.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <limits>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/run_info_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <lucid/sim_truth_t.hpp>
#include <vector>

#include "lucid/common/fake_bus.hpp"
#include "lucid/plant_sim/sample_message.hpp"
#include "lucid/plant_sim/sim_setup.hpp"
#include "lucid/tools/estimate_log.hpp"
#include "lucid/tools/log_replay.hpp"
#include "lucid/tools/republisher.hpp"
#include "testing/lcm_log_file.hpp"

namespace lucid::tools {
namespace {

std::string temp(const std::string& name) {
  return ::testing::TempDir() + "/log_replay_" + ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" +
         name;
}

template <class Msg>
std::vector<uint8_t> encoded(const Msg& m) {
  std::vector<uint8_t> bytes(static_cast<std::size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()));
  return bytes;
}

/// 200 simulated samples (seq 1..200) with their truth; seq 50 repeated, seq 100 missing, one
/// undecodable SENSOR event and a foreign channel.
std::string simulated_log(const SystemConfig& c) {
  std::string path = temp("run.lcmlog");
  lcm::LogFile log(path, "w");
  EXPECT_TRUE(log.good());
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  for (int64_t seq = 1; seq <= 200; ++seq) {
    sim_truth_t truth{};
    truth.seq = seq;
    truth.f_i = sim.truth().out.f_i;
    sensor_sample_t s{};
    plant_sim::fill_sample(sim.measure(), s);
    sim.advance(10.0 * std::sin(0.05 * static_cast<double>(seq)));
    s.seq = seq;
    s.stream_id = 3;
    s.sample_utime = s.utime = 1000000 + 200 * seq;
    if (seq == 100) continue;
    testing::write_event(log, "SENSOR", s, s.utime);
    testing::write_event(log, "SIM_TRUTH", truth, s.utime);
    if (seq == 50) testing::write_event(log, "SENSOR", s, s.utime + 1);
  }
  testing::write_raw_event(log, "SENSOR", {1, 2, 3, 4, 5, 6, 7, 8, 9}, 2000000);
  testing::write_raw_event(log, "OTHER", {1, 2, 3}, 2000001);
  return path;
}

TEST(EstimateLog, EstimatesEverySampleOnceAndPairsTheTruthBySeq) {
  SystemConfig c;
  const std::string path = simulated_log(c);
  const LogEstimate r = estimate_log(path, c, "");
  ASSERT_EQ(r.table.rows(), 199U);
  EXPECT_EQ(r.duplicates, 1);
  EXPECT_EQ(r.lost, 1);
  EXPECT_EQ(r.undecodable, 1);
  EXPECT_EQ(r.other_channels.at("OTHER"), 1);
  EXPECT_EQ(r.other_channels.count("SIM_TRUTH"), 0U);
  ASSERT_EQ(r.problems.size(), 1U);
  EXPECT_NE(r.problems[0].find("does not decode as lucid.sensor_sample_t"), std::string::npos);
  const auto& t = r.table;
  const auto seq = t.data[t.require({"seq"}, path)];
  const auto truth = t.data[t.require({"f_i_true"}, path)];
  const auto estimate = t.data[t.require({"f_i_est"}, path)];
  EXPECT_EQ(seq[98], 99);
  EXPECT_EQ(seq[99], 101);  // 100 is missing
  double sse = 0.0;
  for (std::size_t k = 0; k < t.rows(); ++k) {
    ASSERT_TRUE(std::isfinite(truth[k])) << k;
    if (k >= 100) sse += (estimate[k] - truth[k]) * (estimate[k] - truth[k]);
  }
  EXPECT_LT(std::sqrt(sse / 99.0), 1.0);                    // the bench filter on the bench's own simulation, N
  EXPECT_NEAR(t.data[0][1] - t.data[0][0], 200e-6, 1e-12);  // t from sample_utime
}

TEST(EstimateLog, ALogWithoutSamplesIsAnErrorNamingTheChannel) {
  const std::string path = temp("empty.lcmlog");
  {
    lcm::LogFile log(path, "w");
    testing::write_raw_event(log, "OTHER", {1, 2, 3}, 1);
  }
  try {
    (void)estimate_log(path, SystemConfig{}, "RIG_");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("no decodable RIG_SENSOR events (1 events read)"), std::string::npos)
        << e.what();
  }
}

TEST(Republisher, ForwardsEventsButNeverACommandUnlessAllowed) {
  sensor_sample_t s{};
  s.seq = 5;
  actuator_cmd_t cmd{};
  cmd.seq = 5;
  const auto sample = encoded(s);
  const auto command = encoded(cmd);
  for (const bool allow : {false, true}) {
    FakeBus bus;
    Republisher pub(bus, 1e6, allow);
    pub.publish(0, "SENSOR", sample.data(), sample.size());
    pub.publish(100, "ANY_NAME", command.data(), command.size());  // by fingerprint, not by channel
    ASSERT_EQ(bus.published<sensor_sample_t>("SENSOR").size(), 1U);
    EXPECT_EQ(bus.published<sensor_sample_t>("SENSOR")[0].seq, 5);
    EXPECT_EQ(bus.published<actuator_cmd_t>("ANY_NAME").size(), allow ? 1U : 0U);
    EXPECT_EQ(pub.published(), allow ? 2 : 1);
    EXPECT_EQ(pub.withheld().count("ANY_NAME"), allow ? 0U : 1U);
  }
  FakeBus bus;
  EXPECT_THROW(Republisher(bus, 0.0, false), ConfigError);
  EXPECT_THROW(Republisher(bus, std::nan(""), false), ConfigError);
  // An absurd speed is refused with what is allowed, not turned into an overflowing wait.
  for (const double absurd : {1e-300, 1e-4, 1e12, std::numeric_limits<double>::infinity(), -1.0}) {
    try {
      Republisher pub(bus, absurd, false);
      ADD_FAILURE() << absurd << " was taken";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("--speed"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("from 0.001 to 1e+09"), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(Republisher(bus, Republisher::kMinSpeed, false));
}

TEST(Republisher, AStopDuringALongWaitEndsItAtOnceAndSendsNothingMore) {
  // At the slowest speed a 1 s gap is a 1000 s wait: a stop asked 100 ms in ends it within a
  // poll (50 ms), and the event it waited for is not sent.
  FakeBus bus;
  const auto start = std::chrono::steady_clock::now();
  const auto stop = [start] { return std::chrono::steady_clock::now() - start > std::chrono::milliseconds(100); };
  Republisher pub(bus, Republisher::kMinSpeed, false, stop);
  const auto sample = encoded(sensor_sample_t{});
  EXPECT_TRUE(pub.publish(0, "SENSOR", sample.data(), sample.size()));
  EXPECT_FALSE(pub.publish(1'000'000, "SENSOR", sample.data(), sample.size()));
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(took, 0.1);
  EXPECT_LT(took, 1.0);
  EXPECT_EQ(bus.published<sensor_sample_t>("SENSOR").size(), 1U);
  EXPECT_EQ(pub.published(), 1);
}

TEST(Republisher, OnceStoppedItSendsNothingEvenWhatIsAlreadyDue) {
  // One log event can become several (a replayed estimate and its status): after a stop none
  // goes out, though each is due at once (the first event, at any speed).
  FakeBus bus;
  Republisher pub(bus, Republisher::kMaxSpeed, false, [] { return true; });
  const auto sample = encoded(sensor_sample_t{});
  EXPECT_FALSE(pub.publish(0, "SENSOR", sample.data(), sample.size()));
  EXPECT_FALSE(pub.publish(0, "SENSOR", sample.data(), sample.size()));
  EXPECT_EQ(bus.published<sensor_sample_t>("SENSOR").size(), 0U);
  EXPECT_EQ(pub.published(), 0);
}

/// Publishes a sample at each log time in `ts_us` through `pub`; returns the wall seconds it took.
double replay_seconds(Republisher& pub, const std::vector<int64_t>& ts_us) {
  const auto sample = encoded(sensor_sample_t{});
  const auto start = std::chrono::steady_clock::now();
  for (const int64_t ts : ts_us) pub.publish(ts, "SENSOR", sample.data(), sample.size());
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

TEST(Republisher, AJumpOfTheLogsClockIsNeitherWaitedForNorBurstThrough) {
  constexpr int64_t kHourUs = 3'600'000'000;
  {
    // The recorder's clock stepped an hour ahead mid-log: at 100x that was a 36 s wait.
    FakeBus bus;
    Republisher pub(bus, 100.0, false);
    EXPECT_LT(replay_seconds(pub, {0, 1000, kHourUs + 1000, kHourUs + 2000}), 2.0);
    EXPECT_EQ(pub.clock_jumps(), 1);
    EXPECT_EQ(pub.skipped_us(), kHourUs);
    EXPECT_EQ(bus.published<sensor_sample_t>("SENSOR").size(), 4U);  // nothing lost
    EXPECT_NE(pub.summary("r").find("r: 1 jump(s) of the log's clock (a gap over 10 s, or back) replayed as no gap: "
                                    "3600 s not waited for"),
              std::string::npos)
        << pub.summary("r");
  }
  {
    // ... an hour back: the events after it keep their own pace (50 ms apart), not a burst.
    FakeBus bus;
    Republisher pub(bus, 1.0, false);
    const double took = replay_seconds(pub, {10'000'000, 10'050'000, 10'050'000 - kHourUs, 10'100'000 - kHourUs});
    EXPECT_GE(took, 0.095);
    EXPECT_LT(took, 2.0);
    EXPECT_EQ(pub.clock_jumps(), 1);
    EXPECT_EQ(pub.skipped_us(), 0);
  }
  {
    // Damaged timestamps: no overflow, no hang, every event still sent.
    FakeBus bus;
    Republisher pub(bus, 1.0, false);
    const int64_t lowest = std::numeric_limits<int64_t>::min(), highest = std::numeric_limits<int64_t>::max();
    EXPECT_LT(replay_seconds(pub, {lowest, highest, highest, lowest + 1, 0, highest}), 2.0);
    // Two gaps overflow int64 (counted, not summed); the last two are int64's largest each.
    EXPECT_EQ(pub.clock_jumps(), 4);
    EXPECT_EQ(pub.skipped_us(), highest);  // saturated, not wrapped
    EXPECT_EQ(bus.published<sensor_sample_t>("SENSOR").size(), 6U);
  }
}

TEST(LogReplay, TheOutputGoesBesideTheInputAndIsNeverTheInput) {
  EXPECT_EQ(replay_output_path("runs/a.lcmlog", "", ".replay.lcmlog"), "runs/a.replay.lcmlog");
  EXPECT_EQ(replay_output_path("a.csv", "", ".replay.csv"), "a.replay.csv");
  EXPECT_EQ(replay_output_path("a.csv", "out.csv", ".replay.csv"), "out.csv");
  const std::string input = temp("in.lcmlog");
  std::ofstream(input) << "x";
  EXPECT_THROW((void)replay_output_path(input, input, ".replay.lcmlog"), ConfigError);
}

TEST(LogReplay, TheConfigurationComesFromTheRecordUnlessItIsDamaged) {
  run_info_t info{};
  info.tool = "test";
  info.config_toml = "[robot]\nmass_kg = 3.0\n";
  const std::string intact = temp("intact.lcmlog");
  {
    lcm::LogFile log(intact, "w");
    testing::write_event(log, "RIG_RUN_INFO", info, 1);
  }
  const ReplayConfigSource recorded = replay_config_source(intact, "RIG_", false, false);
  EXPECT_EQ(recorded.base, ReplayConfigSource::Base::kRecorded);
  EXPECT_EQ(recorded.record.config_toml, info.config_toml);
  EXPECT_EQ(replay_config_source(intact, "RIG_", true, false).base, ReplayConfigSource::Base::kConfigFiles);
  EXPECT_EQ(replay_config_source(intact, "", false, false).base, ReplayConfigSource::Base::kConfigFiles);

  const std::string damaged = temp("damaged.lcmlog");
  {
    auto bytes = encoded(info);
    bytes.resize(bytes.size() / 2);  // cut: the record does not decode
    lcm::LogFile log(damaged, "w");
    testing::write_raw_event(log, "RUN_INFO", bytes, 1);
  }
  const ReplayConfigSource refused = replay_config_source(damaged, "", false, false);
  EXPECT_EQ(refused.base, ReplayConfigSource::Base::kRefused);
  ASSERT_EQ(refused.notes.size(), 2U);
  EXPECT_NE(refused.notes[0].find("RUN_INFO at event"), std::string::npos);
  EXPECT_EQ(replay_config_source(damaged, "", false, true).base, ReplayConfigSource::Base::kConfigFiles);
}

}  // namespace
}  // namespace lucid::tools
