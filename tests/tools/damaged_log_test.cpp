// SPDX-License-Identifier: MIT
// Damaged LCM logs (issue 11, point 10): one bit flipped in a data length, a sync word, the
// first sync word or RUN_INFO's payload of a real log (written by lcm::LogFile). The reader
// resynchronises on the next sync word and counts exactly what it skipped; export, metrics,
// estimate and replay report the loss, and fail above 1 % of the bytes without --allow-damaged.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <lucid/run_info_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <lucid/sim_truth_t.hpp>
#include <string>
#include <vector>

#include "lucid/config/config.hpp"
#include "lucid/plant_sim/sample_message.hpp"
#include "lucid/plant_sim/sim_setup.hpp"
#include "lucid/tools/csv.hpp"
#include "lucid/tools/lcm_log.hpp"
#include "testing/lcm_log_file.hpp"
#include "testing/process.hpp"

namespace lucid {
namespace {

constexpr int kSamples = 10000;

/// Per test: ctest runs the tests of this file in parallel processes.
std::string temp(const std::string& name) {
  return ::testing::TempDir() + "/damaged_" + ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" +
         name;
}

/// RUN_INFO, then per tick a SENSOR sample and its SIM_TRUTH: 1 + 2 * kSamples events.
struct CleanLog {
  std::string path;
  std::vector<char> bytes;
  std::vector<std::size_t> offsets;  ///< of every event's sync word
  std::size_t size(std::size_t i) const {
    return (i + 1 < offsets.size() ? offsets[i + 1] : bytes.size()) - offsets[i];
  }
};

std::vector<char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

const CleanLog& clean_log() {
  static const CleanLog log = [] {
    CleanLog w;
    w.path = temp("clean.lcmlog");
    SystemConfig c;
    ConfigSchema schema(c);
    plant_sim::Simulation sim(plant_sim::simulation_params(c));
    {
      lcm::LogFile out(w.path, "w");
      run_info_t info{};
      info.tool = "damaged_log_test";
      info.config_toml = schema.to_toml();
      testing::write_event(out, "RUN_INFO", info, 1);
      for (int k = 0; k < kSamples; ++k) {
        const auto m = sim.measure();
        sensor_sample_t s{};
        s.utime = s.sample_utime = 1000000 + k * 200;
        s.seq = k;
        s.stream_id = 1;  // every producer names its stream: the replay, like the estimator, refuses id 0
        plant_sim::fill_sample(m, s);
        testing::write_event(out, "SENSOR", s, s.utime);
        sim_truth_t tr{};
        tr.seq = k;
        tr.f_i = sim.truth().out.f_i;
        testing::write_event(out, "SIM_TRUTH", tr, s.utime);
        sim.advance(10.0 * std::sin(0.01 * k));
      }
    }
    w.bytes = read_bytes(w.path);
    tools::LogReader r(w.path);
    tools::LogEvent ev;
    while (r.next(ev)) w.offsets.push_back(static_cast<std::size_t>(ev.offset));
    return w;
  }();
  return log;
}

std::string write_damaged(const std::string& name, const std::vector<char>& bytes) {
  const std::string path = temp(name);
  std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path;
}

struct ReadBack {
  int64_t events = 0, sensor = 0;
  tools::LogDamage damage;
  std::vector<std::string> problems;
};

ReadBack read_back(const std::string& path) {
  ReadBack b;
  tools::LogReader r(path);
  tools::LogEvent ev;
  while (r.next(ev)) {
    ++b.events;
    b.sensor += ev.channel == "SENSOR" ? 1 : 0;
  }
  b.damage = r.damage();
  b.problems = r.problems();
  return b;
}

constexpr std::size_t kDataLength = 24;  // offset of the data length in an event header

TEST(DamagedLog, TheCleanLogReadsWhole) {
  const ReadBack b = read_back(clean_log().path);
  EXPECT_EQ(b.events, 1 + 2 * kSamples);
  EXPECT_EQ(b.sensor, kSamples);
  EXPECT_FALSE(b.damage.any());
}

TEST(DamagedLog, ABitFlipInADataLengthSkipsOnlyThatEvent) {
  const CleanLog& log = clean_log();
  std::vector<char> bytes = log.bytes;
  const std::size_t event = 1 + 2 * 500;  // SENSOR sample 500
  const std::size_t at = log.offsets[event] + kDataLength;
  ASSERT_EQ(bytes[at], 0);
  bytes[at] = 0x04;  // 77 -> 67 108 941: past the end of the file (the reader stopped here)
  const ReadBack b = read_back(write_damaged("length.lcmlog", bytes));
  EXPECT_EQ(b.events, 2 * kSamples);  // the reader read 582 samples and stopped before
  EXPECT_EQ(b.sensor, kSamples - 1);
  EXPECT_EQ(b.damage.skipped_bytes, static_cast<int64_t>(log.size(event)));
  EXPECT_EQ(b.damage.spots, 1);
  EXPECT_EQ(b.damage.lost_events, 1);
  EXPECT_EQ(b.damage.file_bytes, static_cast<int64_t>(bytes.size()));
  ASSERT_EQ(b.problems.size(), 1U);
  EXPECT_NE(b.problems[0].find("byte " + std::to_string(log.offsets[event]) + ": event "), std::string::npos)
      << b.problems[0];
  EXPECT_NE(b.problems[0].find("skipped " + std::to_string(log.size(event)) + " bytes to the next sync word"),
            std::string::npos)
      << b.problems[0];
}

TEST(DamagedLog, ADataLengthTooShortResynchronisesOnTheNextEvent) {
  const CleanLog& log = clean_log();
  std::vector<char> bytes = log.bytes;
  const std::size_t event = 1 + 2 * 700;
  const std::size_t at = log.offsets[event] + kDataLength;
  const auto byte = [&](std::size_t i) { return static_cast<uint32_t>(static_cast<uint8_t>(bytes[at + i])); };
  const uint32_t length = (byte(0) << 24U) | (byte(1) << 16U) | (byte(2) << 8U) | byte(3);
  ASSERT_GT(length, 8U);
  for (std::size_t i = 0; i < 4; ++i) bytes[at + i] = static_cast<char>((length - 8) >> (24U - 8U * i));  // 8 left over
  const ReadBack b = read_back(write_damaged("short.lcmlog", bytes));
  EXPECT_EQ(b.events, 1 + 2 * kSamples);  // the short event is read (it does not decode later)
  EXPECT_EQ(b.damage.skipped_bytes, 8);
  EXPECT_EQ(b.damage.spots, 1);
  EXPECT_EQ(b.damage.lost_events, 0);  // the event numbers run on
}

TEST(DamagedLog, ABitFlipInASyncWordSkipsThatEvent) {
  const CleanLog& log = clean_log();
  std::vector<char> bytes = log.bytes;
  const std::size_t event = 2 + 2 * 9000;  // SIM_TRUTH 9000
  bytes[log.offsets[event] + 1] ^= 0x10;
  const ReadBack b = read_back(write_damaged("sync.lcmlog", bytes));
  EXPECT_EQ(b.events, 2 * kSamples);
  EXPECT_EQ(b.sensor, kSamples);
  EXPECT_EQ(b.damage.skipped_bytes, static_cast<int64_t>(log.size(event)));
  EXPECT_EQ(b.damage.lost_events, 1);
}

TEST(DamagedLog, ADamagedFirstSyncWordIsStillALog) {
  const CleanLog& log = clean_log();
  std::vector<char> bytes = log.bytes;
  bytes[0] ^= 0x01;
  const std::string path = write_damaged("first.lcmlog", bytes);
  EXPECT_TRUE(tools::is_lcm_log(path));  // before: false, and the tools read the log as a CSV
  const ReadBack b = read_back(path);
  EXPECT_EQ(b.events, 2 * kSamples);  // all but RUN_INFO
  EXPECT_EQ(b.damage.skipped_bytes, static_cast<int64_t>(log.size(0)));
  EXPECT_EQ(b.damage.lost_events, 1);
  ASSERT_FALSE(b.problems.empty());
  EXPECT_NE(b.problems[0].find("byte 0: bad sync word"), std::string::npos) << b.problems[0];
  // The tools take it as a log (within the 1 % allowed).
  testing::ChildProcess p(LUCID_EXE, {"metrics", path}, temp("first_metrics.out"));
  EXPECT_EQ(p.wait(120.0), 0) << p.output();
  EXPECT_NE(p.output().find("damaged log: skipped " + std::to_string(log.size(0)) + " of " +
                            std::to_string(bytes.size()) + " bytes"),
            std::string::npos)
      << p.output();
  EXPECT_NE(p.output().find("rms_f_i_n"), std::string::npos) << p.output();
}

TEST(DamagedLog, ABinaryFileIsNeitherALogNorACsv) {
  const std::string path = temp("binary.bin");
  std::vector<char> bytes(4096, '\x7f');
  bytes[10] = 0;
  std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  for (const std::string tool : {"metrics", "replay"}) {
    testing::ChildProcess p(LUCID_EXE, {tool, path}, temp("binary_" + tool + ".out"));
    EXPECT_EQ(p.wait(60.0), 2) << p.output();
    EXPECT_NE(p.output().find(path + ": neither an LCM log (no sync word 0xEDA1DA01 in its first 4096 bytes) nor a "
                                     "CSV (binary byte 0x7F at byte 0)"),
              std::string::npos)
        << p.output();
  }
}

/// Flips the sync word of every `step`-th event from `first`: `count` events lost.
std::string heavily_damaged(int count) {
  const CleanLog& log = clean_log();
  std::vector<char> bytes = log.bytes;
  for (int i = 0; i < count; ++i) bytes[log.offsets[static_cast<std::size_t>(100 + 5 * i)]] ^= 0x01;
  return write_damaged("heavy.lcmlog", bytes);
}

struct Tool {
  std::string name;
  std::vector<std::string> args;
};

std::vector<Tool> log_tools(const std::string& log) {
  return {{"export", {"export", log, "-o", temp("heavy_export")}},
          {"metrics", {"metrics", log}},
          {"estimate",
           {"estimate", log, "--calibration", LUCID_SOURCE_DIR "/config/bench.toml", "-o", temp("heavy_estimate.csv")}},
          {"replay", {"replay", log, "-o", temp("heavy_replay.lcmlog")}}};
}

TEST(DamagedLog, EveryLogToolFailsAboveOnePercentUnlessAllowed) {
  const CleanLog& log = clean_log();
  const int lost = 400;  // of 20001 events: 2 %
  const std::string path = heavily_damaged(lost);
  int64_t skipped = 0;
  for (int i = 0; i < lost; ++i) skipped += static_cast<int64_t>(log.size(static_cast<std::size_t>(100 + 5 * i)));
  const ReadBack b = read_back(path);
  ASSERT_EQ(b.events, 1 + 2 * kSamples - lost);
  ASSERT_EQ(b.damage.skipped_bytes, skipped);
  ASSERT_EQ(b.damage.lost_events, lost);
  const std::string counts =
      "damaged log: skipped " + std::to_string(skipped) + " of " + std::to_string(log.bytes.size()) + " bytes";
  for (const Tool& tool : log_tools(path)) {
    testing::ChildProcess p(LUCID_EXE, tool.args, temp("heavy_" + tool.name + ".out"));
    EXPECT_EQ(p.wait(120.0), tools::kDamagedLogExitCode) << tool.name << ": " << p.output();
    EXPECT_NE(p.output().find(counts), std::string::npos) << tool.name << ": " << p.output();
    EXPECT_NE(p.output().find("400 events lost: more than 1 % of the log is lost: failing"), std::string::npos)
        << tool.name << ": " << p.output();
    std::vector<std::string> allowed = tool.args;
    allowed.emplace_back("--allow-damaged");
    testing::ChildProcess q(LUCID_EXE, allowed, temp("heavy_allowed_" + tool.name + ".out"));
    EXPECT_EQ(q.wait(120.0), 0) << tool.name << ": " << q.output();
    EXPECT_NE(q.output().find("MORE THAN 1 % OF THE LOG IS LOST, accepted by --allow-damaged"), std::string::npos)
        << tool.name << ": " << q.output();
  }
}

TEST(DamagedLog, ADamagedRunInfoIsNamedNotARawException) {
  const CleanLog& log = clean_log();
  std::vector<char> bytes = log.bytes;
  // RUN_INFO's data: 8 fingerprint bytes, 8 of utime, then the length of `tool`: 0 made
  // lcm-gen's decoder throw basic_string::_M_replace.
  const std::size_t tool_length = log.offsets[0] + 28 + std::string("RUN_INFO").size() + 16;
  for (std::size_t i = 0; i < 4; ++i) bytes[tool_length + i] = 0;
  const std::string path = write_damaged("run_info.lcmlog", bytes);
  testing::ChildProcess p(LUCID_EXE, {"replay", path, "--no-output"}, temp("run_info_replay.out"));
  EXPECT_EQ(p.wait(120.0), tools::kDamagedLogExitCode) << p.output();
  EXPECT_NE(p.output().find("RUN_INFO at event 0 (byte 0) is damaged: "), std::string::npos) << p.output();
  EXPECT_EQ(p.output().find("_M_replace"), std::string::npos) << p.output();
  testing::ChildProcess q(LUCID_EXE, {"replay", path, "--no-output", "--allow-damaged"},
                          temp("run_info_replay_allowed.out"));
  EXPECT_EQ(q.wait(120.0), 0) << q.output();
  EXPECT_NE(q.output().find("the run record is damaged: replaying with the config files"), std::string::npos)
      << q.output();
  EXPECT_NE(q.output().find("10000 samples"), std::string::npos) << q.output();
  testing::ChildProcess e(LUCID_EXE, {"export", path, "-o", temp("run_info_export")}, temp("run_info_export.out"));
  EXPECT_EQ(e.wait(120.0), 0) << e.output();
  EXPECT_NE(e.output().find("RUN_INFO at event 0 (byte 0) is damaged: string length 0"), std::string::npos)
      << e.output();
  EXPECT_NE(e.output().find("20000 of 20001 events exported"), std::string::npos) << e.output();
}

}  // namespace
}  // namespace lucid
