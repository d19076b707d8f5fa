// SPDX-License-Identifier: MIT
// The process helpers the tools share: a child process run to its end, the executable's
// directory, time stamps for file names.
#include "lucid/common/process.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <regex>

namespace lucid {
namespace {

TEST(Process, RunChildGivesTheExitStatusOrMinusOne) {
  EXPECT_EQ(run_child({"/bin/sh", "-c", "exit 0"}), 0);
  EXPECT_EQ(run_child({"/bin/sh", "-c", "exit 3"}), 3);
  EXPECT_EQ(run_child({"/nonexistent/program"}), 127);        // exec failed in the child
  EXPECT_EQ(run_child({"/bin/sh", "-c", "kill -9 $$"}), -1);  // killed: no exit status
  EXPECT_EQ(run_child({}), -1);
}

TEST(Process, ExecutableDirIsThisTestsDirectory) {
  EXPECT_TRUE(std::filesystem::exists(executable_dir() + "/common_test"));
}

TEST(Process, TimeStampsHaveTheirFormats) {
  EXPECT_TRUE(std::regex_match(local_time_stamp(), std::regex("[0-9]{8}-[0-9]{6}"))) << local_time_stamp();
  EXPECT_TRUE(std::regex_match(utc_time_text(), std::regex("[0-9]{4}-[0-9]{2}-[0-9]{2} [0-9]{2}:[0-9]{2}:[0-9]{2}")))
      << utc_time_text();
}

}  // namespace
}  // namespace lucid
