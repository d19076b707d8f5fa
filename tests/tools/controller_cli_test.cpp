// SPDX-License-Identifier: MIT
// `lucid tune` and `lucid request` end to end: verdicts as exit codes, eq. 2.8 gains, the TOML
// it writes loads back, and bad input is named. (Requests to a live controller:
// tests/system/controller_fault_test.cpp.)
#include <gtest/gtest.h>

#include <string>

#include "testing/process.hpp"

namespace lucid {
namespace {

using testing::ChildProcess;

struct Run {
  int rc;
  std::string out;
};

/// A log file of its own per call: ctest runs the tests of this file in parallel processes.
std::string unique_log(const std::string& what) {
  static int calls = 0;
  return ::testing::TempDir() + "/lucid_" + what + "_" +
         ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" + std::to_string(++calls) + ".log";
}

Run tune(const std::vector<std::string>& args) {
  std::vector<std::string> all = {"tune"};
  all.insert(all.end(), args.begin(), args.end());
  ChildProcess p(LUCID_EXE, all, unique_log("tune"));
  Run r{p.wait(60.0), ""};
  r.out = p.output();
  return r;
}

TEST(TuneCli, DefaultsAreStableEverywhere) {
  const auto r = tune({});
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("stable (Routh-Hurwitz)"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("UNSTABLE"), std::string::npos) << r.out;
}

TEST(TuneCli, UnstableGainsExitOneAndSayWhy) {
  const auto delay = tune({"--controller.kp_force", "16", "--sensors.delay_s", "0.01"});
  EXPECT_EQ(delay.rc, 1) << delay.out;
  EXPECT_NE(delay.out.find("full   UNSTABLE: spectral radius"), std::string::npos) << delay.out;
  const auto eq28 = tune({"--free", "kp_force=4"});  // eq. 2.8's K_df closes the one-tick loop
  EXPECT_EQ(eq28.rc, 1) << eq28.out;
  EXPECT_NE(eq28.out.find("pole near -1.157"), std::string::npos) << eq28.out;
}

TEST(TuneCli, WritesCriticallyDampedGainsThatLoadBack) {
  const std::string path = ::testing::TempDir() + "/lucid_tuned.toml";
  const auto r = tune({"--free", "kp_force=1", "-o", path});
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("K_pa = -8 kg, K_ia = 565.685 N*s/m, K_pf = 1, K_df = 0.113137 s"), std::string::npos) << r.out;
  const auto back = tune({"--config", LUCID_SOURCE_DIR "/config/bench.toml", "--config", path});
  EXPECT_EQ(back.rc, 0) << back.out;
  EXPECT_NE(back.out.find("K_pa = -8 kg, K_ia = 565.685 N*s/m, K_pf = 1, K_df = 0.113137 s"), std::string::npos)
      << back.out;
}

TEST(TuneCli, BadFreeGainIsNamed) {
  const auto name = tune({"--free", "kp_nothing=1"});
  EXPECT_EQ(name.rc, 2) << name.out;
  EXPECT_NE(name.out.find("'kp_nothing' is not one of"), std::string::npos) << name.out;
  const auto value = tune({"--free", "kp_force=abc"});
  EXPECT_EQ(value.rc, 2) << value.out;
  EXPECT_NE(value.out.find("'abc' is not a number"), std::string::npos) << value.out;
  const auto range = tune({"--free", "kp_force=-3"});
  EXPECT_EQ(range.rc, 2) << range.out;
  EXPECT_NE(range.out.find("kp_force must be > -1"), std::string::npos) << range.out;
}

Run request(const std::vector<std::string>& args) {
  std::vector<std::string> all = {"request"};
  all.insert(all.end(), args.begin(), args.end());
  ChildProcess p(LUCID_EXE, all, unique_log("request"));
  Run r{p.wait(60.0), ""};
  r.out = p.output();
  return r;
}

TEST(RequestCli, BadInputIsNamedAndNoControllerIsExitThree) {
  const std::string url = "--lcm-url=" + testing::lcm_url_for_port(17470);
  const auto bogus = request({"bogus", url});
  EXPECT_EQ(bogus.rc, 2) << bogus.out;
  EXPECT_NE(bogus.out.find("'bogus' is not one of: arm, run"), std::string::npos) << bogus.out;
  const auto mode = request({"run", "sideways", url});
  EXPECT_EQ(mode.rc, 2) << mode.out;
  EXPECT_NE(mode.out.find("mode 'sideways' is not allowed"), std::string::npos) << mode.out;
  const auto force = request({"force", "lots", url});
  EXPECT_EQ(force.rc, 2) << force.out;
  EXPECT_NE(force.out.find("'lots' is not a force in N"), std::string::npos) << force.out;
  const auto nobody = request({"arm", url, "--timeout", "0.3"});
  EXPECT_EQ(nobody.rc, 3) << nobody.out;
  EXPECT_NE(nobody.out.find("no answer on CONTROLLER_STATUS"), std::string::npos) << nobody.out;
}

}  // namespace
}  // namespace lucid
