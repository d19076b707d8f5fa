// SPDX-License-Identifier: MIT
// Issue "Controller", point 7, over LCM with the real processes: stop the estimator mid-run and
// the controller ramps to zero force within fault_ramp_s and reports why; resume it and the
// controller stays at zero until a reset, arm and run request (sent with `lucid request`).
#include <gtest/gtest.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/controller_status_t.hpp>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "lucid/common/bus.hpp"
#include "testing/process.hpp"
#include "testing/watch.hpp"

namespace lucid {
namespace {

using testing::ChildProcess;

/// The three processes in lockstep on their own port, the controller autostarting in FULL with
/// on_estimate_loss = `loss`, and a listener.
struct Rig {
  Rig(int port, const std::string& tag, const std::string& loss) : url(testing::lcm_url_for_port(port)), listen(url) {
    const std::string dir = ::testing::TempDir() + "/lucid_" + tag;
    const std::vector<std::string> common = {"--lcm-url",
                                             url,
                                             "--log-level",
                                             "info",
                                             "--controller.autostart",
                                             "true",
                                             "--controller.max_sample_age_s",
                                             "0",
                                             "--controller.estimate_wait_s",
                                             "0.25",
                                             "--controller.on_estimate_loss",
                                             loss};
    estimator = std::make_unique<ChildProcess>(LUCID_ESTIMATOR_EXE, common, dir + "_estimator.log");
    controller = std::make_unique<ChildProcess>(LUCID_CONTROLLER_EXE, common, dir + "_controller.log");
    std::vector<std::string> plant_args = common;
    plant_args.insert(plant_args.end(),
                      {"--clock", "lockstep", "--duration", "0", "--plant_sim.startup_timeout_s", "30"});
    plant = std::make_unique<ChildProcess>(LUCID_PLANT_SIM_EXE, plant_args, dir + "_plant.log");
  }
  std::string url;
  testing::Watch listen;
  std::unique_ptr<ChildProcess> estimator, controller, plant;
};

int lucid_request(const std::string& url, const std::vector<std::string>& words, const std::string& session,
                  std::string* output) {
  std::vector<std::string> args = {"request"};
  args.insert(args.end(), words.begin(), words.end());
  args.insert(args.end(), {"--lcm-url", url, "--session", session, "--timeout", "10"});
  ChildProcess p(LUCID_EXE, args, ::testing::TempDir() + "/lucid_fault_request.log");
  const int rc = p.wait(30.0);
  *output = p.output();
  return rc;
}

TEST(ControllerFault, StoppedEstimatorRampsToZeroWithinTheBoundAndReArmsOnlyOnRequest) {
  Rig rig(17460, "fault", "stop");
  testing::Watch& listen = rig.listen;
  const std::string& url = rig.url;
  ChildProcess& estimator = *rig.estimator;
  ChildProcess& controller = *rig.controller;
  ChildProcess& plant = *rig.plant;

  // Running in FULL with real force for a while.
  ASSERT_TRUE(listen.wait_for_command(
      [](const actuator_cmd_t& c) { return c.mode == actuator_cmd_t::MODE_FULL && c.seq > 3000; }, 60.0))
      << controller.output();
  estimator.signal(SIGSTOP);
  ASSERT_TRUE(
      listen.wait_for_command([](const actuator_cmd_t& c) { return c.mode == actuator_cmd_t::MODE_FAULT; }, 30.0))
      << controller.output();
  constexpr int64_t kRampTicks = 100;  // fault_ramp_s 0.02 s at 5 kHz
  const int64_t after = listen.command().seq + 2 * kRampTicks;
  ASSERT_TRUE(listen.wait_for_command([&](const actuator_cmd_t& c) { return c.seq > after; }, 30.0));
  const auto cmds = listen.commands();
  int64_t first_fault = -1;
  double at_fault = 0.0, previous = 0.0;
  for (const auto& [seq, c] : cmds) {
    if (first_fault < 0 && c.mode == actuator_cmd_t::MODE_FAULT) {
      first_fault = seq;
      at_fault = std::fabs(previous);
    }
    if (first_fault >= 0) {
      EXPECT_EQ(c.mode, actuator_cmd_t::MODE_FAULT) << seq;
      EXPECT_LE(std::fabs(c.f_r), std::fabs(previous) + 1e-12) << "the ramp only goes down, seq " << seq;
      if (seq >= first_fault + kRampTicks - 1) {
        EXPECT_EQ(c.f_r, 0.0) << "zero within the bound, seq " << seq;
      }
      EXPECT_TRUE(c.flags & actuator_cmd_t::FLAG_SAFE_STOP);
    }
    previous = c.f_r;
  }
  ASSERT_GE(first_fault, 0);
  EXPECT_GT(at_fault, 0.0);  // it was pushing when the fault came: the ramp had work to do
  const auto st = listen.status();
  EXPECT_EQ(st.mode, actuator_cmd_t::MODE_FAULT);
  EXPECT_TRUE(st.faults & controller_status_t::FAULT_ESTIMATE);
  EXPECT_EQ(st.transition_text, "estimate stale");
  EXPECT_NE(controller.output().find("FULL -> FAULT: estimate stale"), std::string::npos) << controller.output();

  // Resume: the estimator catches up, the controller stays latched at zero force.
  estimator.signal(SIGCONT);
  const int64_t resumed = listen.command().seq;
  ASSERT_TRUE(listen.wait_for_command([&](const actuator_cmd_t& c) { return c.seq > resumed + 3000; }, 60.0));
  EXPECT_EQ(listen.command().mode, actuator_cmd_t::MODE_FAULT);
  EXPECT_EQ(listen.command().f_r, 0.0);

  // Only requests re-arm it: run before reset is refused, then reset, arm, run.
  std::string out;
  EXPECT_EQ(lucid_request(url, {"run", "full"}, "11", &out), 1) << out;
  EXPECT_NE(out.find("fault latched"), std::string::npos) << out;
  EXPECT_EQ(lucid_request(url, {"reset"}, "11", &out), 0) << out;
  EXPECT_EQ(lucid_request(url, {"arm"}, "11", &out), 0) << out;
  EXPECT_EQ(lucid_request(url, {"arm"}, "12", &out), 1) << out;  // another session
  EXPECT_NE(out.find("another session"), std::string::npos) << out;
  EXPECT_EQ(lucid_request(url, {"run", "full"}, "11", &out), 0) << out;
  EXPECT_TRUE(listen.wait_for_command(
      [](const actuator_cmd_t& c) { return c.mode == actuator_cmd_t::MODE_FULL && std::fabs(c.f_r) > 1.0; }, 30.0));
  // A desired force while running; gains only when not running, and only stable ones.
  EXPECT_EQ(lucid_request(url, {"force", "2"}, "11", &out), 0) << out;
  EXPECT_EQ(lucid_request(url, {"gains", "--controller.kp_force", "6"}, "11", &out), 1) << out;
  EXPECT_NE(out.find("gains change only when not running"), std::string::npos) << out;
  EXPECT_EQ(lucid_request(url, {"disarm"}, "11", &out), 0) << out;
  EXPECT_EQ(lucid_request(url, {"gains", "--controller.kd_force_s", "0.2"}, "11", &out), 1) << out;  // one-tick loop
  EXPECT_NE(out.find("gains fail the closed-loop stability check"), std::string::npos) << out;
  EXPECT_EQ(lucid_request(url, {"gains", "--controller.kp_force", "6"}, "11", &out), 0) << out;
  // Loop accounting in the status (published after every request; give the listener time).
  for (int i = 0; i < 200 && listen.status().kp_force != 6.0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const auto acct = listen.status();
  EXPECT_GT(acct.commands, 3000);
  EXPECT_GT(acct.latency_us_max, 0.0);
  EXPECT_GE(acct.latency_us_max, acct.latency_us_p99);
  EXPECT_GE(acct.latency_us_p99, acct.latency_us_p50);
  EXPECT_EQ(acct.kp_force, 6.0);

  EXPECT_EQ(plant.stop(10.0), 0) << plant.output();
  EXPECT_EQ(estimator.stop(10.0), 0);
  EXPECT_EQ(controller.stop(10.0), 0) << controller.output();
}

}  // namespace
}  // namespace lucid

namespace lucid {
namespace {

TEST(ControllerFault, StoppedEstimatorDegradesToFeedforwardAndAccelerationWhenConfigured) {
  Rig rig(17461, "degrade", "degrade");
  testing::Watch& listen = rig.listen;
  ChildProcess& estimator = *rig.estimator;
  ChildProcess& controller = *rig.controller;
  ChildProcess& plant = *rig.plant;
  ASSERT_TRUE(listen.wait_for_command(
      [](const actuator_cmd_t& c) { return c.mode == actuator_cmd_t::MODE_FULL && c.seq > 3000; }, 60.0))
      << controller.output();
  estimator.signal(SIGSTOP);
  ASSERT_TRUE(listen.wait_for_command(
      [](const actuator_cmd_t& c) { return (c.flags & actuator_cmd_t::FLAG_DEGRADED) != 0; }, 30.0))
      << controller.output();
  const int64_t from = listen.command().seq;
  ASSERT_TRUE(listen.wait_for_command([&](const actuator_cmd_t& c) { return c.seq > from + 2000; }, 30.0));
  // FF + acc keep working on the raw sensors: the robot still follows the human.
  double sum_sq = 0.0;
  int n = 0;
  for (const auto& [seq, c] : listen.commands()) {
    if (seq <= from + 500) continue;  // after the force-feedback fade
    EXPECT_EQ(c.mode, actuator_cmd_t::MODE_FF_ACC) << seq;
    EXPECT_TRUE(c.flags & actuator_cmd_t::FLAG_DEGRADED) << seq;
    EXPECT_TRUE(c.flags & actuator_cmd_t::FLAG_NO_ESTIMATE) << seq;
    EXPECT_EQ(c.f_fb_force, 0.0) << seq;
    sum_sq += c.f_r * c.f_r;
    ++n;
  }
  ASSERT_GT(n, 1000);
  EXPECT_GT(std::sqrt(sum_sq / n), 5.0) << "degraded, not stopped";
  const auto st = listen.status();
  EXPECT_TRUE(st.degraded);
  EXPECT_EQ(st.faults, 0);
  EXPECT_EQ(st.transition_text, "estimate stale");
  estimator.signal(SIGCONT);
  EXPECT_EQ(plant.stop(10.0), 0) << plant.output();
  EXPECT_EQ(estimator.stop(10.0), 0);
  EXPECT_EQ(controller.stop(10.0), 0) << controller.output();
  EXPECT_NE(controller.output().find("FULL -> FF_ACC (degraded): estimate stale"), std::string::npos)
      << controller.output();
}

}  // namespace
}  // namespace lucid
