// SPDX-License-Identifier: MIT
// lucid record's handshakes with lcm-logger, against a fake logger that appends to the file
// when asked whether it is alive (each poll): the start waits for the logger's copy of the run
// record, the drain for the closing copy behind everything the logger still held, each with
// its failures named. The byte search finds a copy written across two polls and none before
// its start. (Record.* in tests/system runs both with the real lcm-logger.)
#include "lucid/tools/logger_sync.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <lucid/run_info_t.hpp>
#include <string>
#include <vector>

#include "lucid/common/fake_bus.hpp"
#include "lucid/tools/lcm_log.hpp"

namespace lucid::tools {
namespace {

std::string scratch(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/logger_sync";
  std::filesystem::create_directories(dir);
  return dir + "/" + name;
}

void append(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::app);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

run_info_t record(const std::string& tool) {
  run_info_t info{};
  info.utime = 1700000000000000;
  info.tool = tool;
  info.config_toml = std::string(3000, 'c');  // a real record's size, a few KiB
  return info;
}

/// A log file that holds 64 bytes of earlier messages.
std::string fresh_log(const std::string& name) {
  const std::string path = scratch(name);
  std::filesystem::remove(path);
  append(path, std::vector<uint8_t>(64, 1));
  return path;
}

std::vector<uint8_t> encoded(const run_info_t& m) {
  std::vector<uint8_t> b(static_cast<std::size_t>(m.getEncodedSize()));
  (void)m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

TEST(AppearsAfter, FindsACopyWrittenAcrossTwoPollsAndNoneBeforeItsStart) {
  const std::string path = scratch("search.bin");
  const std::vector<uint8_t> needle = {0xED, 0xA1, 0xDA, 0x01, 7, 8, 9};
  std::filesystem::remove(path);
  append(path, needle);  // a copy before the start: not the one awaited
  append(path, std::vector<uint8_t>(100, 0));
  auto from = static_cast<std::streamoff>(std::filesystem::file_size(path));
  EXPECT_FALSE(appears_after(path, needle, from));
  append(path, std::vector<uint8_t>(needle.begin(), needle.begin() + 3));
  EXPECT_FALSE(appears_after(path, needle, from));
  EXPECT_EQ(from, 107);  // keeps the 3 new bytes (within needle length - 1) for the next search
  append(path, std::vector<uint8_t>(needle.begin() + 3, needle.end()));
  EXPECT_TRUE(appears_after(path, needle, from));
  std::streamoff none = 0;
  EXPECT_FALSE(appears_after(scratch("missing.bin"), needle, none));
}

TEST(DrainLogger, WaitsForTheClosingCopyBehindWhatTheLoggerStillHeld) {
  const std::string path = fresh_log("drain.lcmlog");
  FakeBus bus;
  const run_info_t closing = record("lucid record (closing record)");
  int polls = 0;
  // A logger 10 polls behind: it writes 1 KiB of older messages per poll, then the closing copy.
  const auto logger = [&] {
    ++polls;
    if (polls <= 10) {
      append(path, std::vector<uint8_t>(1024, 2));
    } else if (polls == 11) {
      EXPECT_FALSE(bus.published<run_info_t>("RUN_INFO").empty());
      append(path, encoded(closing));
    }
    return true;
  };
  EXPECT_EQ(drain_logger(bus, "RUN_INFO", closing, path, logger, [] { return false; }), "");
  EXPECT_EQ(polls, 11);
}

TEST(DrainLogger, NamesALoggerThatStalledExitedOrWasCutShort) {
  const std::string path = fresh_log("stall.lcmlog");
  FakeBus bus;
  const run_info_t closing = record("lucid record (closing record)");
  const auto never = [] { return false; };
  const auto t0 = std::chrono::steady_clock::now();
  DrainLimits limits;
  limits.stall = std::chrono::milliseconds(1500);
  EXPECT_EQ(drain_logger(
                bus, "RUN_INFO", closing, path, [] { return true; }, never, limits),
            "the log did not grow for 1500 ms");
  EXPECT_GE(std::chrono::steady_clock::now() - t0, limits.stall);
  // Republished while it waited (every 0.5 s), in case a full socket dropped a copy.
  EXPECT_GE(bus.published<run_info_t>("RUN_INFO").size(), 3U);
  // A logger that keeps writing older messages, past the limit.
  limits.limit = std::chrono::milliseconds(300);
  const auto busy = [&] {
    append(path, std::vector<uint8_t>(16, 3));
    return true;
  };
  EXPECT_EQ(drain_logger(bus, "RUN_INFO", closing, path, busy, never, limits),
            "it was still writing older messages after 300 ms");
  EXPECT_EQ(drain_logger(
                bus, "RUN_INFO", closing, path, [] { return true; }, [] { return true; }),
            "stopped at once by a second stop signal");
  EXPECT_EQ(drain_logger(
                bus, "RUN_INFO", closing, path, [] { return false; }, never),
            "lcm-logger exited");
}

TEST(AwaitLogger, ReturnsOnceTheLoggersCopyOfTheRecordIsInTheFile) {
  const std::string path = scratch("start.lcmlog");
  const run_info_t info = record("lucid record");
  {
    LogWriter w(path);
    w.write_message(info.utime, "RUN_INFO", info);
    w.close();
  }
  FakeBus bus;
  int polls = 0;
  const auto logger = [&] {
    if (++polls == 3) {  // the logger starts listening: it logs the next republished copy
      LogWriter w(path, true);
      w.write_message(info.utime, "RUN_INFO", bus.published<run_info_t>("RUN_INFO").back());
      w.close();
    }
    return true;
  };
  EXPECT_EQ(await_logger(bus, "RUN_INFO", info, path, logger, [] { return false; }), "");
  EXPECT_EQ(count_events(path), 2);
  EXPECT_EQ(await_logger(
                bus, "RUN_INFO", info, scratch("never.lcmlog"), [] { return false; }, [] { return false; }),
            "exited");
}

}  // namespace
}  // namespace lucid::tools
