// SPDX-License-Identifier: MIT
// Issue "Fail-safe defects", over LCM with the real processes in real time, each defect as the
// hostile test reproduced it: forged future-seq commands and samples, a request flood, a killed
// estimator under scripts/sim's settings, a stalled controller, a killed plant, a second
// publisher, a seq-0 sample mid-run, absurd estimates, out-of-range gains, undecodable
// messages. Every rule is the one docs/SAFETY.md states. Ports 17520..17539.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/controller_request_t.hpp>
#include <lucid/controller_status_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <lucid/sim_truth_t.hpp>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "lucid/common/bus.hpp"
#include "testing/lcm_log_file.hpp"
#include "testing/process.hpp"
#include "testing/watch.hpp"

namespace lucid {
namespace {

using testing::ChildProcess;
using testing::sleep_s;
using testing::Watch;
using Clock = std::chrono::steady_clock;

/// scripts/sim's real-time settings (the shipped simulation configuration).
std::vector<std::string> sim_realtime(const std::string& url) {
  return {"--lcm-url",
          url,
          "--log-level",
          "info",
          "--controller.autostart",
          "true",
          "--controller.max_sample_age_s",
          "0",
          "--controller.max_estimate_age_ticks",
          "50",
          "--controller.recover_after_s",
          "0.05"};
}

/// The three processes in real time on their own port, with a watch.
struct Rig {
  Rig(int port, const std::string& tag, double duration_s, const std::vector<std::string>& extra = {})
      : url(testing::lcm_url_for_port(port)), dir(::testing::TempDir() + "/lucid_safety_" + tag), watch(url) {
    std::vector<std::string> common = sim_realtime(url);
    common.insert(common.end(), extra.begin(), extra.end());
    estimator = std::make_unique<ChildProcess>(LUCID_ESTIMATOR_EXE, common, dir + "_estimator.log");
    std::vector<std::string> ctl = common;
    ctl.insert(ctl.end(), {"--summary", dir + "_controller.json"});
    controller = std::make_unique<ChildProcess>(LUCID_CONTROLLER_EXE, ctl, dir + "_controller.log");
    std::vector<std::string> plant_args = common;
    plant_args.insert(plant_args.end(), {"--clock", "realtime", "--duration", std::to_string(duration_s),
                                         "--plant_sim.startup_timeout_s", "30", "--summary", dir + "_plant.json"});
    plant = std::make_unique<ChildProcess>(LUCID_PLANT_SIM_EXE, plant_args, dir + "_plant.log");
  }
  std::string plant_summary() const { return testing::read_file(dir + "_plant.json"); }
  std::string controller_summary() const { return testing::read_file(dir + "_controller.json"); }
  void stop_all() {
    for (ChildProcess* p : {plant.get(), estimator.get(), controller.get()}) {
      if (p->running()) {
        EXPECT_EQ(p->stop(10.0), 0) << p->output();
      }
    }
  }
  std::string url, dir;
  Watch watch;
  std::unique_ptr<ChildProcess> estimator, controller, plant;
};

// Point 1: one COMMAND with seq = live + 10^9 and 200 N held the drive for 15 034 ticks.
TEST(Safety, FutureSeqCommandsAndSamplesNeverReachTheDrive) {
  Rig rig(17520, "future", 3.0);
  Watch& w = rig.watch;
  ASSERT_TRUE(w.wait_full(2500)) << rig.controller->output();
  const auto live = w.command();
  ASSERT_NE(live.source_id, 0);
  ASSERT_NE(live.stream_id, 0);
  actuator_cmd_t forged = live;  // the controller's own ids: the strongest forgery
  forged.f_r = 200.0;
  forged.seq = live.seq + 1000000000;
  w.publish("COMMAND", forged);
  forged.seq = std::numeric_limits<int64_t>::max();
  forged.f_r = 9.5;
  w.publish("COMMAND", forged);
  // The indirect path: a sample one million ticks ahead on the live stream.
  sensor_sample_t ahead = w.sample();
  ahead.seq += 1000000;
  w.publish("SENSOR", ahead);
  const int64_t forged_at = live.seq;
  ASSERT_EQ(rig.plant->wait(30.0), 0) << rig.plant->output();
  const auto truth = w.truth();
  // The forged forces are exact values the controller's law does not produce: the drive
  // followed a forgery if it was ever commanded one of them. (A bound on |f_r| would also catch
  // the real law's own peaks after a stall of this shared machine.)
  int64_t after = 0;
  int64_t followed_forgery = 0;
  for (const auto& [seq, t] : truth) {
    if (seq <= forged_at) continue;
    ++after;
    if (t.f_r_commanded == 200.0 || t.f_r_commanded == 9.5) ++followed_forgery;
  }
  EXPECT_GT(after, 2000);
  EXPECT_EQ(followed_forgery, 0) << "the drive applied a forged command";
  // The real samples were still answered after the forged one: commands continue past it.
  const auto cmds = w.commands();
  const auto real_end = cmds.lower_bound(forged_at + 100000);  // the forged ones are far beyond
  ASSERT_NE(real_end, cmds.begin());
  EXPECT_GT(std::prev(real_end)->first, forged_at + 2000);
  EXPECT_EQ(cmds.count(ahead.seq), 0U) << "the forged sample was answered";
  const std::string plant = rig.plant_summary();
  EXPECT_GE(testing::json_number(plant, "commands_rejected"), 2.0) << plant;
  // The drive kept applying the real commands (a latched forgery, or a wedged stream, would stop them).
  EXPECT_GT(testing::json_number(plant, "commands_received"), 0.5 * testing::json_number(plant, "ticks")) << plant;
  EXPECT_NE(plant.find("\"future seq (answers a sample not yet published)\": 2"), std::string::npos) << plant;
  // Still running to the end (the status after the plant's end reports the lost samples).
  EXPECT_EQ(std::prev(real_end)->second.mode, actuator_cmd_t::MODE_FULL);
  EXPECT_GE(w.status().rejected_samples, 1);
  rig.stop_all();
  EXPECT_NE(rig.estimator->output().find("1 future seqs"), std::string::npos) << rig.estimator->output();
}

// Point 2: 43 851 refused SET_GAINS in 1 s put the controller 4.08 s behind.
// Returns true, having checked nothing else, only when `may_retry` and the disarm met a latched
// fault of lost samples alone (a seq gap: the shared CI machine once stalled the controller for
// 120 ms next to clang-tidy, p99 119 359 us). The caller then runs the flood once more, strictly.
bool request_flood_trial(int port, const std::string& tag, bool may_retry) {
  Rig rig(port, tag, 4.0);
  Watch& w = rig.watch;
  EXPECT_TRUE(w.wait_full(2500)) << rig.controller->output();
  controller_request_t r{};
  r.kind = controller_request_t::KIND_SET_GAINS;
  r.robot_mass_kg = 16.0;
  r.ki_acc_n_s_per_m = 300.0;
  r.kp_force = 8.0;
  r.kd_force_s = 0.01;
  const auto start = Clock::now();
  int64_t sent = 0;
  while (Clock::now() - start < std::chrono::seconds(1)) {
    for (int i = 0; i < 40; ++i) {
      r.session_id = 1000 + sent;
      r.request_id = ++sent;
      w.request(r);
    }
    sleep_s(0.001);
  }
  // During a flood of other kinds, a disarm has its own budget.
  controller_request_t disarm{};
  disarm.kind = controller_request_t::KIND_DISARM;
  disarm.session_id = 42;
  disarm.request_id = 424242;
  w.request(disarm);
  for (int i = 0; i < 2000; ++i) {
    r.request_id = ++sent;
    w.request(r);
  }
  EXPECT_TRUE(w.wait_for([&] { return w.answer(424242).utime != 0; }, 5.0));
  const auto st = w.answer(424242);
  constexpr int32_t kLostSamples = controller_status_t::FAULT_SEQ_GAP;
  if (may_retry && !st.accepted && st.refusal == controller_status_t::REFUSAL_FAULT_LATCHED &&
      st.faults == kLostSamples) {
    std::printf(
        "NOTE: the disarm was answered but met a latched seq-gap fault (%lld samples missing, "
        "latency p99 %g us): this machine stalled the loop; running the flood once more\n",
        static_cast<long long>(st.seq_gaps), st.latency_us_p99);
    rig.stop_all();
    return true;
  }
  EXPECT_TRUE(st.accepted) << "refusal " << static_cast<int>(st.refusal) << ": " << st.refusal_text << "; faults "
                           << st.faults << ", " << st.transition_text;
  EXPECT_EQ(st.mode, actuator_cmd_t::MODE_DISABLED);
  // Disarmed, SET_GAINS is admissible: what the rate limit admits runs the stability analysis.
  const auto again = Clock::now();
  const int64_t phase2 = sent + 1;
  while (Clock::now() - again < std::chrono::milliseconds(500)) {
    for (int i = 0; i < 40; ++i) {
      r.session_id = 1000 + sent;
      r.request_id = ++sent;
      w.request(r);
    }
    sleep_s(0.001);
  }
  EXPECT_TRUE(w.wait_for(
      [&] {
        const auto last = w.status();
        return last.accepted && last.request_id >= phase2;  // gains analysed and taken
      },
      5.0));
  if (rig.plant->wait(30.0) != 0) {
    ADD_FAILURE() << rig.plant->output();
    return false;
  }
  rig.stop_all();
  const std::string ctl = rig.controller_summary();
  const std::string plant = rig.plant_summary();
  std::printf(
      "flood: %lld sent; controller: received %g, dropped %g, latency p50 %g us p99 %g us; plant: %g "
      "watchdog ticks of %g\n",
      static_cast<long long>(sent), testing::json_number(ctl, "requests_received"),
      testing::json_number(ctl, "requests_dropped"), testing::json_number(ctl, "latency_us_p50"),
      testing::json_number(ctl, "latency_us_p99"), testing::json_number(plant, "watchdog_zero_ticks"),
      testing::json_number(plant, "ticks"));
  EXPECT_GT(testing::json_number(ctl, "requests_received"), 0.5 * static_cast<double>(sent)) << ctl;
  EXPECT_GT(testing::json_number(ctl, "requests_dropped"), 0.9 * testing::json_number(ctl, "requests_received"));
  // Before: latency p50 4.08 s and the drive zeroed on 55 % of the ticks. The bounds leave room
  // for a loaded CI machine (real time on 2 shared vCPUs); the figures printed above are the result.
  EXPECT_LT(testing::json_number(ctl, "latency_us_p50"), 20000.0) << ctl;
  EXPECT_LT(testing::json_number(plant, "watchdog_zero_ticks"), 0.3 * testing::json_number(plant, "ticks")) << plant;
  EXPECT_NE(rig.controller->output().find("dropped unread by the rate limit"), std::string::npos);
  return false;
}

TEST(Safety, ARequestFloodCostsTheLoopNothingAndADisarmStillGetsThrough) {
  if (request_flood_trial(17521, "flood", /*may_retry=*/true)) request_flood_trial(17533, "flood_again", false);
}

// Issue 16, item 1: with scripts/sim's process set running, a stranger holding only the public
// message types sent DISARM, then ARM + RUN under a fresh session, and became the owner. Now
// the controller refuses, counts and names every request that lacks the operators' key.
TEST(Safety, AStrangerWithoutTheKeyCanNeitherDisarmNorTakeOverTheController) {
  Rig rig(17534, "stranger", 30.0);
  Watch& w = rig.watch;
  ASSERT_TRUE(w.wait_full(2500)) << rig.controller->output();
  const auto stranger = [&](int8_t kind, int64_t session, int64_t id, const AuthKey* key) {
    controller_request_t r{};
    r.utime = wall_utime();
    r.kind = kind;
    r.mode = actuator_cmd_t::MODE_FULL;
    r.session_id = session;
    r.request_id = id;
    if (key != nullptr) (void)sign_request(r, "CONTROLLER_REQUEST", *key, id);
    w.publish("CONTROLLER_REQUEST", r);
    EXPECT_TRUE(w.wait_for([&] { return w.answer(id).utime != 0; }, 10.0)) << id;
    return w.answer(id);
  };
  const int64_t owner = w.status().owner_session;
  const AuthKey other = generate_key();
  struct Try {
    int8_t kind;
    int64_t session;
    const AuthKey* key;
  };
  const Try tries[] = {
      {controller_request_t::KIND_DISARM, owner, nullptr}, {controller_request_t::KIND_DISARM, 0x5eed, nullptr},
      {controller_request_t::KIND_ARM, 0x5eed, nullptr},   {controller_request_t::KIND_RUN, 0x5eed, nullptr},
      {controller_request_t::KIND_DISARM, owner, &other},  {controller_request_t::KIND_RESET_FAULT, 0x5eed, &other}};
  int64_t id = 9000;
  for (const Try& t : tries) {
    const auto st = stranger(t.kind, t.session, ++id, t.key);
    EXPECT_FALSE(st.accepted) << id;
    EXPECT_EQ(st.refusal, controller_status_t::REFUSAL_UNAUTHENTICATED) << id << ": " << st.refusal_text;
    EXPECT_NE(st.refusal_text.find("unauthenticated"), std::string::npos) << st.refusal_text;
    EXPECT_EQ(st.mode, actuator_cmd_t::MODE_FULL) << id;
    EXPECT_EQ(st.owner_session, owner) << id;
    EXPECT_EQ(st.request_session, 0) << "an unauthenticated request's answer names no session";
  }
  // The operator's own request, recorded and sent again within the age window: a replay.
  controller_request_t force{};
  force.kind = controller_request_t::KIND_SET_FORCE_TARGET;
  force.f_des_n = 0.0;
  force.session_id = 77;
  force.request_id = 9100;
  force.utime = wall_utime();
  const controller_request_t recorded =
      testing::signed_request(force, "CONTROLLER_REQUEST", testing::throwaway_key().key);
  w.publish("CONTROLLER_REQUEST", recorded);
  ASSERT_TRUE(w.wait_for([&] { return w.answer(9100).utime != 0; }, 10.0));
  // Authentic: taken (autostart leaves the controller without an owner) or refused as another session's.
  EXPECT_TRUE(w.answer(9100).accepted || w.answer(9100).refusal == controller_status_t::REFUSAL_SESSION_BUSY)
      << w.answer(9100).refusal_text;
  controller_request_t again = recorded;
  again.request_id = 9100;
  w.publish("CONTROLLER_REQUEST", again);
  ASSERT_TRUE(w.wait_for([&] { return w.status().requests_replayed >= 1; }, 10.0));
  const auto st = w.status();
  EXPECT_EQ(st.refusal, controller_status_t::REFUSAL_REPLAYED) << st.refusal_text;
  EXPECT_NE(st.refusal_text.find("replayed: auth_counter"), std::string::npos) << st.refusal_text;
  EXPECT_EQ(st.requests_unauthenticated, 6);
  EXPECT_EQ(st.requests_replayed, 1);
  EXPECT_EQ(st.mode, actuator_cmd_t::MODE_FULL);
  // Still pushing in FULL: the drive followed none of it.
  const int64_t now_seq = w.command().seq;
  ASSERT_TRUE(w.wait_for_command([&](const actuator_cmd_t& c) { return c.seq > now_seq + 1000; }, 10.0));
  EXPECT_EQ(w.command().mode, actuator_cmd_t::MODE_FULL);
  // A stranger's flood uses up only the budget of refusals: the operator's next request is answered.
  for (int i = 0; i < 500; ++i) {
    controller_request_t junk{};
    junk.utime = wall_utime();
    junk.kind = controller_request_t::KIND_ARM;
    junk.session_id = 0x5eed;
    junk.request_id = 20000 + i;
    w.publish("CONTROLLER_REQUEST", junk);
  }
  force.request_id = 9150;
  w.request(force);
  ASSERT_TRUE(w.wait_for([&] { return w.answer(9150).utime != 0; }, 10.0)) << "the operator's request was dropped";
  EXPECT_TRUE(w.answer(9150).accepted || w.answer(9150).refusal == controller_status_t::REFUSAL_SESSION_BUSY)
      << w.answer(9150).refusal_text;
  // The operator, with the key, still disarms at once.
  controller_request_t disarm{};
  disarm.kind = controller_request_t::KIND_DISARM;
  disarm.session_id = owner != 0 ? owner : 77;
  disarm.request_id = 9200;
  w.request(disarm);
  ASSERT_TRUE(w.wait_for([&] { return w.answer(9200).utime != 0; }, 10.0));
  EXPECT_TRUE(w.answer(9200).accepted) << w.answer(9200).refusal_text;
  EXPECT_EQ(w.answer(9200).mode, actuator_cmd_t::MODE_DISABLED);
  rig.stop_all();
  EXPECT_NE(rig.controller->output().find("requests: authenticated with the key of"), std::string::npos)
      << rig.controller->output();
}

// Point 8: SET_GAINS accepted robot_mass_kg -16, 0, 1e-300, kp_force -0.5, kd_force_s -0.01.
TEST(Safety, GainsOutsideTheConfigurationsRangesAreRefusedNamingTheField) {
  const std::string url = testing::lcm_url_for_port(17522);
  Watch w(url);
  ChildProcess controller(LUCID_CONTROLLER_EXE, {"--lcm-url", url}, ::testing::TempDir() + "/lucid_safety_gains.log");
  ASSERT_TRUE(w.wait_for([&] { return w.status().utime != 0; }, 30.0)) << controller.output();
  struct Case {
    int field;
    double value;
    const char* text;
  };
  const Case cases[] = {{0, -16.0, "robot_mass_kg = -16 is out of range"},
                        {0, 0.0, "robot_mass_kg = 0 is out of range"},
                        {0, 1e-300, "robot_mass_kg = 1e-300 is out of range"},
                        {3, -0.5, "kp_force = -0.5 is out of range"},
                        {4, -0.01, "kd_force_s = -0.01 is out of range"}};
  int64_t id = 100;
  for (const Case& k : cases) {
    controller_request_t r{};
    r.kind = controller_request_t::KIND_SET_GAINS;
    r.session_id = 5;
    r.request_id = ++id;
    r.robot_mass_kg = 16.0;
    r.ki_acc_n_s_per_m = 300.0;
    r.kp_force = 8.0;
    r.kd_force_s = 0.01;
    double* const f[] = {&r.robot_mass_kg, &r.kp_acc_kg, &r.ki_acc_n_s_per_m, &r.kp_force, &r.kd_force_s};
    *f[k.field] = k.value;
    w.request(r);
    ASSERT_TRUE(w.wait_for([&] { return w.answer(id).utime != 0; }, 10.0)) << controller.output();
    const auto st = w.answer(id);
    EXPECT_FALSE(st.accepted) << k.text;
    EXPECT_EQ(st.refusal, controller_status_t::REFUSAL_BAD_VALUE) << k.text;
    EXPECT_NE(st.refusal_text.find(k.text), std::string::npos) << st.refusal_text;
    EXPECT_EQ(st.kp_force, 8.0);  // unchanged
  }
  EXPECT_EQ(controller.stop(10.0), 0);
}

// Point 3: kill -9 of the estimator under scripts/sim's settings froze the command for 5 000 ticks.
TEST(Safety, AKilledEstimatorChangesTheCommandWithin51TicksUnderTheSimSettings) {
  Rig rig(17523, "estkill", 3.0);
  Watch& w = rig.watch;
  ASSERT_TRUE(w.wait_full(2500)) << rig.controller->output();
  rig.estimator->signal(SIGKILL);
  sleep_s(0.3);
  const int64_t last_estimate = w.estimate().seq;
  ASSERT_GE(last_estimate, 2500);  // the command at 2500 answered its estimate
  ASSERT_TRUE(w.wait_for([&] { return w.command().seq > last_estimate + 1000; }, 30.0));
  const auto cmds = w.commands();
  int64_t checked = 0;
  for (const auto& [seq, c] : cmds) {
    if (seq <= last_estimate + 51) continue;
    ++checked;
    EXPECT_TRUE(c.flags & actuator_cmd_t::FLAG_DEGRADED) << "seq " << seq << " (last estimate " << last_estimate << ")";
    EXPECT_TRUE(c.flags & actuator_cmd_t::FLAG_NO_ESTIMATE) << seq;
  }
  EXPECT_GT(checked, 900);
  // The command is not frozen: it keeps following the sensors.
  double lo = 1e9, hi = -1e9;
  for (const auto& [seq, c] : cmds) {
    if (seq > last_estimate + 200) lo = std::min(lo, c.f_r), hi = std::max(hi, c.f_r);
  }
  EXPECT_GT(hi - lo, 1.0);
  rig.plant->stop(10.0);
  rig.controller->stop(10.0);
}

// With on_estimate_loss = "stop", an estimate 50 ticks late faults the controller: a stall of
// this shared machine in the first second (CI runs other tests and clang-tidy beside it) can
// fault it before the estimator is killed, which tests nothing. Then, and only then, the trial
// runs once more, strictly, with a NOTE. Returns true when it should.
bool estimator_stop_trial(int port, const std::string& tag, bool may_retry) {
  Rig rig(port, tag, 3.0, {"--controller.on_estimate_loss", "stop"});
  Watch& w = rig.watch;
  const bool ready = w.wait_for(
      [&] {
        const auto c = w.command();
        return c.mode == actuator_cmd_t::MODE_FAULT ||
               (c.mode == actuator_cmd_t::MODE_FULL && c.seq > 2500 && std::fabs(c.f_r) > 0.5);
      },
      60.0);
  if (!ready || w.command().mode == actuator_cmd_t::MODE_FAULT) {
    if (may_retry && ready) {
      std::printf(
          "NOTE: the controller faulted before the estimator was killed (%s: this machine stalled the "
          "start): running the trial once more\n",
          w.status().transition_text.c_str());
      rig.stop_all();
      return true;
    }
    ADD_FAILURE() << "never 2500 commands in FULL: " << rig.controller->output();
    return false;
  }
  rig.estimator->signal(SIGKILL);
  sleep_s(0.3);
  const int64_t last_estimate = w.estimate().seq;
  if (!w.wait_for([&] { return w.command().seq > last_estimate + 1000; }, 30.0)) {
    ADD_FAILURE() << "no commands after the estimator was killed: " << rig.controller->output();
    return false;
  }
  for (const auto& [seq, c] : w.commands()) {
    if (seq > last_estimate + 51 + 100) {
      EXPECT_EQ(c.f_r, 0.0) << seq;
    }
  }
  rig.plant->stop(10.0);
  rig.controller->stop(10.0);
  return false;
}

TEST(Safety, AKilledEstimatorWithStopReachesZeroWithin151Ticks) {
  if (estimator_stop_trial(17524, "eststop", /*may_retry=*/true)) estimator_stop_trial(17535, "eststop_again", false);
}

// Point 4: after SIGSTOP of the controller the command stepped 0 -> -16.6 N on resume.
TEST(Safety, AStalledControllerResumesThroughItsRampNeverWithAStep) {
  Rig rig(17525, "stall", 4.0);
  Watch& w = rig.watch;
  ASSERT_TRUE(w.wait_full(5000)) << rig.controller->output();
  rig.controller->signal(SIGSTOP);
  const int64_t stopped_at = w.sample().seq;
  sleep_s(0.2);
  rig.controller->signal(SIGCONT);
  ASSERT_EQ(rig.plant->wait(30.0), 0) << rig.plant->output();
  // The drive's watchdog zeroed the force during the stall (a step down: the drive's own
  // safety). What matters is the way back up: the first force applied after the zero stretch
  // and the largest rise of |f_r| in one tick over the next 500 ticks (up to the next zero: a
  // later blip of this VM re-enters on its own, shorter ramp), next to the same figure over the
  // 500 ticks before the stall (real time on this VM: late commands are held, then the newest
  // applies, so the force moves by a few N per tick without any stall).
  const auto truth = w.truth();
  int64_t zero_run = 0, resume_seq = -1;
  for (const auto& [seq, t] : truth) {
    if (seq < stopped_at) continue;
    zero_run = t.f_r_applied == 0.0 ? zero_run + 1 : (zero_run >= 100 ? zero_run : 0);
    if (zero_run >= 100 && t.f_r_applied != 0.0) {
      resume_seq = seq;
      break;
    }
  }
  ASSERT_GT(resume_seq, 0) << "no zero stretch of 100 ticks after the stall";
  const auto max_rise = [&truth, resume_seq](int64_t from, int64_t to) {
    double rise = 0.0;
    for (auto it = truth.find(from); it != truth.end() && it->first < to && std::next(it) != truth.end(); ++it) {
      if (it->first > resume_seq && std::next(it)->second.f_r_applied == 0.0) break;  // the next zero
      rise = std::max(rise, std::fabs(std::next(it)->second.f_r_applied) - std::fabs(it->second.f_r_applied));
    }
    return rise;
  };
  const double first = truth.at(resume_seq).f_r_applied;
  const double after = max_rise(resume_seq - 1, resume_seq + 500);
  const double before = max_rise(stopped_at - 600, stopped_at - 100);
  // The command the drive followed there, found by its exact value among the controller's: it
  // must come through the re-entry ramp. On a loaded machine the ramp's first commands may come
  // late and never apply, so the first one applied can be a few ramp steps in.
  const double followed = truth.at(resume_seq).f_r_commanded;
  const auto cmds = w.commands();
  const auto source = std::find_if(cmds.lower_bound(stopped_at), cmds.end(),
                                   [followed](const auto& c) { return c.second.f_r == followed; });
  std::printf(
      "stall: %lld zero ticks, first force after it %.3f N (seq %lld, following %.3f N of the command for seq "
      "%lld), largest rise per tick %.3f N after, %.3f N before the stall\n",
      static_cast<long long>(zero_run), first, static_cast<long long>(resume_seq), followed,
      static_cast<long long>(source == cmds.end() ? -1 : source->first), after, before);
  ASSERT_NE(source, cmds.end()) << "the drive followed " << followed << " N, which the controller never sent";
  EXPECT_NE(source->second.flags & actuator_cmd_t::FLAG_RAMPING, 0) << "re-entered without its ramp: a step";
  EXPECT_LT(std::fabs(followed), 10.0);  // a few ramp steps; was a step to -16.6 N
  EXPECT_LT(after, 10.0);                // was -149.6 N
  rig.stop_all();
  const std::string ctl = rig.controller_summary();
  EXPECT_GE(testing::json_number(ctl, "drive_restarts"), 1.0) << ctl;
  EXPECT_NE(w.command().mode, actuator_cmd_t::MODE_FAULT);  // resumed, not faulted
}

// Point 5: kill -9 of the plant left the controller reporting FULL.
TEST(Safety, AKilledPlantFaultsTheControllerWithinTheSampleTimeout) {
  Rig rig(17526, "plantkill", 0.0);
  Watch& w = rig.watch;
  ASSERT_TRUE(w.wait_full(2500)) << rig.controller->output();
  rig.plant->signal(SIGKILL);
  const auto killed = Clock::now();
  ASSERT_TRUE(w.wait_for(
      [&] {
        const auto st = w.status();
        return st.mode == actuator_cmd_t::MODE_FAULT && (st.faults & controller_status_t::FAULT_SAMPLE_LOST) != 0;
      },
      5.0))
      << rig.controller->output();
  const double took_s = std::chrono::duration<double>(Clock::now() - killed).count();
  EXPECT_LT(took_s, 0.5);  // sample_timeout_s 0.1 s, plus this VM's scheduling
  const auto st = w.status();
  EXPECT_TRUE(st.sample_lost);
  EXPECT_EQ(st.transition_reason, controller_status_t::REASON_SAMPLE_LOST);
  EXPECT_NE(rig.controller->output().find("FULL -> FAULT: no sensor sample"), std::string::npos);
  sleep_s(0.3);
  EXPECT_NE(rig.estimator->output().find("the sample source is dead or stalled"), std::string::npos)
      << rig.estimator->output();
  rig.stop_all();
}

// Point 6: a seq-0 SENSOR mid-run reset the controller and the filter.
TEST(Safety, ASeqZeroSampleMidRunResetsNothing) {
  Rig rig(17527, "seq0", 3.0);
  Watch& w = rig.watch;
  ASSERT_TRUE(w.wait_full(2500)) << rig.controller->output();
  sensor_sample_t s = w.sample();
  const int64_t at = s.seq;
  s.seq = 0;
  w.publish("SENSOR", s);
  ASSERT_EQ(rig.plant->wait(30.0), 0) << rig.plant->output();
  // A reset would have put the controller back to DISABLED (12.4 N -> 0 in one tick).
  int64_t after = 0;
  for (const auto& [seq, c] : w.commands()) {
    if (seq <= at) continue;
    ++after;
    EXPECT_TRUE(c.mode == actuator_cmd_t::MODE_FULL || c.mode == actuator_cmd_t::MODE_FF_ACC) << seq;
  }
  EXPECT_GT(after, 5000);
  rig.stop_all();
  EXPECT_EQ(rig.controller->output().find("took over"), std::string::npos) << rig.controller->output();
  EXPECT_NE(rig.estimator->output().find(", 0 stream restarts"), std::string::npos) << rig.estimator->output();
}

// Point 6: two process sets on one URL and prefix both "succeeded".
TEST(Safety, ASecondPlantOnTheSameChannelsIsAConflictNotAMerge) {
  Rig rig(17528, "second", 0.0);
  Watch& w = rig.watch;
  ASSERT_TRUE(w.wait_full(2500)) << rig.controller->output();
  ChildProcess second(LUCID_PLANT_SIM_EXE,
                      {"--lcm-url", rig.url, "--clock", "realtime", "--duration", "1", "--plant_sim.startup_timeout_s",
                       "0", "--summary", rig.dir + "_second.json"},
                      rig.dir + "_second.log");
  ASSERT_TRUE(w.wait_for(
      [&] {
        const auto st = w.status();
        return st.mode == actuator_cmd_t::MODE_FAULT && (st.faults & controller_status_t::FAULT_STREAM_CONFLICT) != 0;
      },
      10.0))
      << rig.controller->output();
  const auto st = w.status();
  EXPECT_GT(st.stream_conflicts, 0);
  EXPECT_EQ(st.transition_reason, controller_status_t::REASON_STREAM_CONFLICT);
  EXPECT_EQ(second.wait(30.0), 0) << second.output();
  // The second plant's drive applied none of the first controller's commands.
  const std::string second_summary = testing::read_file(rig.dir + "_second.json");
  EXPECT_GT(testing::json_number(second_summary, "commands_rejected"), 100.0) << second_summary;
  EXPECT_EQ(testing::json_number(second_summary, "commands_received"), 0.0) << second_summary;
  rig.stop_all();
  EXPECT_NE(rig.estimator->output().find("from another stream"), std::string::npos) << rig.estimator->output();
}

// Point 6: `lucid replay --realtime` onto a live set reset the controller twice.
TEST(Safety, AReplayOntoALiveSetIsAConflictNotAReset) {
  Rig rig(17532, "replay", 0.0);
  Watch& w = rig.watch;
  // A recorded stream of its own (another stream id), 0.6 s at 5 kHz.
  const std::string log = rig.dir + "_recorded.lcmlog";
  {
    lcm::LogFile out(log, "w");
    ASSERT_TRUE(out.good());
    for (int64_t k = 0; k < 3000; ++k) {
      sensor_sample_t s{};
      s.utime = s.sample_utime = 1000000 + k * 200;
      s.seq = k;
      s.stream_id = 777;
      s.valid = s.fresh = sensor_sample_t::X_R | sensor_sample_t::X_H;
      testing::write_event(out, "SENSOR", s, s.utime);
    }
  }
  ASSERT_TRUE(w.wait_full(2500)) << rig.controller->output();
  ChildProcess replay(LUCID_EXE, {"replay", log, "--realtime", "--no-output", "--lcm-url", rig.url},
                      rig.dir + "_replay.log");
  ASSERT_TRUE(w.wait_for(
      [&] {
        const auto st = w.status();
        return st.mode == actuator_cmd_t::MODE_FAULT && (st.faults & controller_status_t::FAULT_STREAM_CONFLICT) != 0;
      },
      10.0))
      << rig.controller->output() << replay.output();
  EXPECT_EQ(replay.wait(30.0), 0) << replay.output();
  rig.stop_all();
  EXPECT_EQ(rig.controller->output().find("took over"), std::string::npos) << rig.controller->output();
  EXPECT_NE(rig.estimator->output().find(", 0 stream restarts"), std::string::npos) << rig.estimator->output();
}

// Point 7: an ESTIMATE with f_i = 1e4 or 1e300 arriving first gave a +-250 N saturated command.
TEST(Safety, AbsurdEstimatesNeverDriveTheRobot) {
  Rig rig(17529, "absurd", 3.0);
  Watch& w = rig.watch;
  ASSERT_TRUE(w.wait_full(2500)) << rig.controller->output();
  const estimate_t real = w.estimate();
  ASSERT_NE(real.source_id, 0);
  const int64_t from = w.command().seq;
  std::atomic<int> forged{0};
  w.on_sample([&](const sensor_sample_t& s) {
    if (forged >= 1000) return;
    estimate_t e = real;  // the real estimator's id, this very sample
    e.seq = s.seq;
    e.stream_id = s.stream_id;
    e.sample_utime = s.sample_utime;
    // Absurd values, and a plausible f_i with an absurd rate (K_df would turn it into 10^7 N).
    e.f_i = forged % 3 == 0 ? 1e4 : (forged % 3 == 1 ? 1e300 : real.f_i);
    e.fd_i = forged % 3 == 2 ? 1e9 : real.fd_i;
    ++forged;
    w.publish("ESTIMATE", e);
  });
  ASSERT_EQ(rig.plant->wait(30.0), 0) << rig.plant->output();
  EXPECT_EQ(forged.load(), 1000);
  int64_t saturated_full = 0;
  for (const auto& [seq, c] : w.commands()) {
    if (seq > from && c.mode == actuator_cmd_t::MODE_FULL && (c.flags & actuator_cmd_t::FLAG_SATURATED))
      ++saturated_full;
  }
  EXPECT_EQ(saturated_full, 0);
  double max_applied = 0.0;
  for (const auto& [seq, t] : w.truth()) {
    if (seq > from) max_applied = std::max(max_applied, std::fabs(t.f_r_applied));
  }
  EXPECT_LT(max_applied, 150.0);
  const auto st = w.status();
  EXPECT_GT(st.rejected_estimates + st.stream_conflicts, 100) << st.rejected_estimates << " " << st.stream_conflicts;
  rig.stop_all();
}

// Point 13: every bad message printed "error -1 decoding ...!!!" while the count stayed 0.
TEST(Safety, UndecodableMessagesAreCountedAndReportedAtABoundedRate) {
  Rig rig(17530, "garbage", 2.0);
  Watch& w = rig.watch;
  ASSERT_TRUE(w.wait_full(2500)) << rig.controller->output();
  for (int i = 0; i < 500; ++i) {
    w.publish_raw("SENSOR", std::string(60, static_cast<char>(i)));
    w.publish_raw("ESTIMATE", "short");
    w.publish_raw("CONTROLLER_REQUEST", std::string(200, 'x'));
  }
  ASSERT_EQ(rig.plant->wait(30.0), 0) << rig.plant->output();
  sleep_s(0.3);
  const auto st = w.status();
  EXPECT_GE(st.decode_errors, 1500);
  // Still running the law: a machine this test shares may delay an estimate, and the supervisor
  // then rightly steps down to FF+acc for a while (CI saw it beside clang-tidy); garbage must
  // not stop or fault it.
  const int8_t mode = w.command().mode;
  EXPECT_TRUE(mode == actuator_cmd_t::MODE_FULL || mode == actuator_cmd_t::MODE_FF_ACC ||
              mode == actuator_cmd_t::MODE_FF)
      << "mode " << static_cast<int>(mode);
  rig.stop_all();
  for (const auto* p : {rig.controller.get(), rig.estimator.get()}) {
    const std::string out = p->output();
    EXPECT_EQ(out.find("decoding"), std::string::npos) << out.substr(0, 2000);
    EXPECT_NE(out.find("messages did not decode"), std::string::npos) << out.substr(0, 2000);
  }
}

}  // namespace
}  // namespace lucid
