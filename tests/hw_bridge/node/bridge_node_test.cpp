// SPDX-License-Identifier: MIT
// lucid-hw-bridge against lucid-board-emu, in one process over a real pty: the handshake and
// CONFIG, the cable pulled and put back (reconnect, the outage in BRIDGE_STATUS, the gap in
// SENSOR's seq), requests only when live (a replayed one is refused, a repeated request_id too),
// the board's own refusals (a CONFIG with unstable gains, a firmware build other than expected),
// and the board faulting with zero force when the bridge stops sending heartbeats.
#include "lucid/hw_bridge/node/bridge_node.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/controller_status_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <string>
#include <thread>
#include <vector>

#include "lucid/common/fake_bus.hpp"
#include "lucid/hw_bridge/config_payload.hpp"
#include "lucid/hw_bridge/emu/board_emu.hpp"
#include "testing/request_key.hpp"

namespace lucid::hw_bridge {
namespace {

namespace fs = std::filesystem;

/// A scratch folder for the pty link.
struct Scratch {
  Scratch() {
    char tmpl[] = "/tmp/lucid-bridge-test-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~Scratch() { fs::remove_all(path); }
  std::string path;
};

/// The emulator on its own thread, with its own (fake) bus for SIM_TRUTH.
class EmuThread {
 public:
  EmuThread(const SystemConfig& c, const EmuOptions& o) : emu_(c, truth_bus_, Channels{"EMU_"}, o) {
    thread_ = std::thread([this] { emu_.run([this] { return stop_.load(); }); });
  }
  ~EmuThread() { join(); }
  void join() {
    if (thread_.joinable()) thread_.join();
  }
  void stop() {
    stop_ = true;
    join();
  }
  [[nodiscard]] const BoardEmu& emu() const { return emu_; }

 private:
  FakeBus truth_bus_;
  BoardEmu emu_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

SystemConfig emu_config(double duration_s) {
  SystemConfig c;
  c.plant_sim.duration_s = duration_s;
  c.plant_sim.startup_timeout_s = 5.0;
  return c;
}

/// Polls the bridge until `done()` or `timeout_s` of wall time.
template <class Done>
bool poll_until(BridgeNode& bridge, double timeout_s, Done done) {
  const int64_t until = monotonic_us() + seconds_to_us(timeout_s);
  while (monotonic_us() < until) {
    bridge.poll_once(2000);
    if (done()) return true;
  }
  return false;
}

struct Heard {
  std::vector<int64_t> sensor_seq;
  std::vector<bridge_status_t> bridge;
  std::vector<controller_status_t> controller;
};

void listen(Bus& bus, Heard& heard, const Channels& ch) {
  bus.subscribe<sensor_sample_t>(ch.sensor(),
                                 [&heard](const sensor_sample_t& s) { heard.sensor_seq.push_back(s.seq); });
  bus.subscribe<bridge_status_t>(ch.bridge_status(), [&heard](const bridge_status_t& b) { heard.bridge.push_back(b); });
  bus.subscribe<controller_status_t>(ch.controller_status(),
                                     [&heard](const controller_status_t& s) { heard.controller.push_back(s); });
}

TEST(BridgeNode, HandshakesAndReconnectsAfterTheCableIsPulled) {
  Scratch dir;
  EmuOptions eo;
  eo.link_path = dir.path + "/board";
  eo.unplug_at_s = 0.4;
  eo.unplug_for_s = 0.3;
  const SystemConfig c = emu_config(1.2);
  EmuThread emu(c, eo);
  LcmBus bus("memq://");
  const Channels ch{"B1_"};
  Heard heard;
  listen(bus, heard, ch);
  BridgeOptions bo;
  bo.device = eo.link_path;
  bo.backoff_min_s = 0.02;
  BridgeNode bridge(c, bus, ch, bo);
  ASSERT_TRUE(poll_until(bridge, 5.0, [&] { return bridge.state() == LinkState::kReady; })) << bridge.state_text();
  // Out, and back: READY again with the reconnect counted.
  ASSERT_TRUE(poll_until(bridge, 5.0, [&] { return bridge.state() == LinkState::kDisconnected; }));
  ASSERT_TRUE(poll_until(bridge, 5.0, [&] { return bridge.state() == LinkState::kReady; })) << bridge.state_text();
  (void)poll_until(bridge, 0.2, [] { return false; });
  const bridge_status_t b = bridge.bridge_status();
  EXPECT_GE(b.reconnects, 1);
  EXPECT_GT(b.last_outage_s, 0.2);
  EXPECT_LT(b.last_outage_s, 2.0);
  EXPECT_EQ(b.crc_errors, 0);
  EXPECT_GT(b.heartbeat_rtt_us, 0.0);
  EXPECT_LT(b.heartbeat_rtt_us, 200000.0);
  // The gap is in the log: SENSOR's seq jumps by the outage's ticks (the board kept ticking).
  int64_t largest_jump = 0;
  for (std::size_t i = 1; i < heard.sensor_seq.size(); ++i) {
    largest_jump = std::max(largest_jump, heard.sensor_seq[i] - heard.sensor_seq[i - 1]);
  }
  EXPECT_GT(largest_jump, static_cast<int64_t>(0.2 * c.loop.rate_hz));
  EXPECT_EQ(b.seq_gaps, 0);  // nothing lost while connected: the outage is counted as one
  bool saw_outage = false;
  for (const auto& s : heard.bridge) saw_outage = saw_outage || s.state == bridge_status_t::STATE_DISCONNECTED;
  EXPECT_TRUE(saw_outage);
}

TEST(BridgeNode, ForwardsOnlyLiveRequestsAndTheBoardFaultsWithoutHeartbeats) {
  Scratch dir;
  EmuOptions eo;
  eo.link_path = dir.path + "/board";
  const SystemConfig c = emu_config(2.5);
  EmuThread emu(c, eo);
  LcmBus bus("memq://");
  const Channels ch{"B2_"};
  Heard heard;
  listen(bus, heard, ch);
  BridgeOptions bo;
  bo.device = eo.link_path;
  bo.key = testing::throwaway_key().key;
  BridgeNode bridge(c, bus, ch, bo);
  ASSERT_TRUE(poll_until(bridge, 5.0, [&] { return bridge.state() == LinkState::kReady; })) << bridge.state_text();
  (void)poll_until(bridge, 0.05, [] { return false; });  // a healthy estimate on the board first
  const auto make = [&](int64_t id, int8_t kind, int64_t utime, int8_t mode = 0) {
    controller_request_t r{};
    r.utime = utime;
    r.session_id = 0x1234567890LL;
    r.request_id = id;
    r.kind = kind;
    r.mode = mode;
    return r;
  };
  const auto request = [&](int64_t id, int8_t kind, int64_t utime, int8_t mode = 0) {
    bus.publish(ch.controller_request(), testing::signed_request(make(id, kind, utime, mode), ch.controller_request()));
  };
  const auto answer_to = [&](int64_t id) {
    const controller_status_t* a = nullptr;
    (void)poll_until(bridge, 2.0, [&] {
      for (const auto& s : heard.controller) {
        if (s.request_id == id) a = &s;
      }
      return a != nullptr;
    });
    return a != nullptr ? *a : controller_status_t{};
  };
  // A request from a recorded log: its utime is an hour old.
  request(1, controller_request_t::KIND_ARM, bus.wall_us() - 3600LL * 1000000);
  controller_status_t a = answer_to(1);
  EXPECT_FALSE(a.accepted);
  EXPECT_EQ(a.refusal, controller_status_t::REFUSAL_STALE);
  EXPECT_NE(a.refusal_text.find("stale: utime"), std::string::npos) << a.refusal_text;
  // A stranger's ARM: unsigned, or signed under another key, or changed after signing.
  bus.publish(ch.controller_request(), make(10, controller_request_t::KIND_ARM, bus.wall_us()));
  a = answer_to(10);
  EXPECT_FALSE(a.accepted);
  EXPECT_EQ(a.refusal, controller_status_t::REFUSAL_UNAUTHENTICATED) << a.refusal_text;
  bus.publish(ch.controller_request(), testing::signed_request(make(11, controller_request_t::KIND_ARM, bus.wall_us()),
                                                               ch.controller_request(), generate_key()));
  a = answer_to(11);
  EXPECT_EQ(a.refusal, controller_status_t::REFUSAL_UNAUTHENTICATED) << a.refusal_text;
  EXPECT_NE(a.refusal_text.find("does not verify"), std::string::npos) << a.refusal_text;
  controller_request_t changed = testing::signed_request(
      make(12, controller_request_t::KIND_SET_FORCE_TARGET, bus.wall_us()), ch.controller_request());
  changed.f_des_n = 50.0;
  bus.publish(ch.controller_request(), changed);
  a = answer_to(12);
  EXPECT_EQ(a.refusal, controller_status_t::REFUSAL_UNAUTHENTICATED) << a.refusal_text;
  request(2, controller_request_t::KIND_ARM, bus.wall_us());  // accepted: none of the three armed the board
  a = answer_to(2);
  EXPECT_TRUE(a.accepted) << a.refusal_text;
  request(2, controller_request_t::KIND_DISARM, bus.wall_us());  // the same request_id again
  heard.controller.clear();
  a = answer_to(2);
  EXPECT_FALSE(a.accepted);
  EXPECT_NE(a.refusal_text.find("repeat or a replay"), std::string::npos) << a.refusal_text;
  const controller_request_t run = testing::signed_request(
      make(3, controller_request_t::KIND_RUN, bus.wall_us(), actuator_cmd_t::MODE_FF), ch.controller_request());
  bus.publish(ch.controller_request(), run);
  a = answer_to(3);
  EXPECT_TRUE(a.accepted) << a.refusal_text;
  ASSERT_TRUE(poll_until(bridge, 2.0, [&] {
    return !heard.controller.empty() && heard.controller.back().mode == actuator_cmd_t::MODE_FF;
  }));
  // The same signed bytes again (a recording played back within the age window): a replay.
  heard.controller.clear();
  bus.publish(ch.controller_request(), run);
  a = answer_to(3);
  EXPECT_EQ(a.refusal, controller_status_t::REFUSAL_REPLAYED) << a.refusal_text;
  // The owner's disarm, forged: unsigned. Refused, and the board keeps running.
  heard.controller.clear();
  bus.publish(ch.controller_request(), make(13, controller_request_t::KIND_DISARM, bus.wall_us()));
  a = answer_to(13);
  EXPECT_EQ(a.refusal, controller_status_t::REFUSAL_UNAUTHENTICATED) << a.refusal_text;
  EXPECT_GE(a.requests_unauthenticated, 4);
  EXPECT_EQ(a.requests_replayed, 1);
  EXPECT_EQ(a.requests_stale, 1);
  // A flood from another client: rate limited; the owner's disarm still goes through.
  for (int64_t id = 100; id < 140; ++id) {
    controller_request_t r{};
    r.utime = bus.wall_us();
    r.session_id = 0x777;
    r.request_id = id;
    r.kind = controller_request_t::KIND_SET_FORCE_TARGET;
    bus.publish(ch.controller_request(), testing::signed_request(r, ch.controller_request()));
  }
  (void)poll_until(bridge, 0.05, [] { return false; });
  EXPECT_GT(bridge.bridge_status().requests_refused, 20);
  request(4, controller_request_t::KIND_DISARM, bus.wall_us());
  a = answer_to(4);
  EXPECT_TRUE(a.accepted) << a.refusal_text;
  (void)poll_until(bridge, 1.0, [] { return false; });  // the rate limit refills; then arm again for the silence
  request(6, controller_request_t::KIND_ARM, bus.wall_us());
  a = answer_to(6);
  EXPECT_TRUE(a.accepted) << a.refusal_text;
  request(7, controller_request_t::KIND_RUN, bus.wall_us(), actuator_cmd_t::MODE_FF);
  a = answer_to(7);
  EXPECT_TRUE(a.accepted) << a.refusal_text;
  // The bridge stops: no heartbeats. The board faults (host lost) and its force goes to zero.
  emu.join();
  const std::string summary = emu.emu().summary_json();
  EXPECT_NE(summary.find("\"board_heartbeat_misses\": 1"), std::string::npos) << summary;
  EXPECT_EQ(emu.emu().board().mode(), controller::Mode::kFault);
  EXPECT_EQ(emu.emu().board().applied_n(), 0.0F);
  EXPECT_NE(emu.emu().board().faults() & controller::fault::kHostLost, 0U);
}

/// The calling thread's CPU time, us: what a pass of the bridge costs, whatever the scheduler
/// did to it meanwhile.
int64_t thread_cpu_us() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

/// The bridge of a starved host: once slow, every SENSOR it publishes costs `publish_cost_us` of
/// CPU, so it decodes the board's 5 kHz stream slower than it comes (the rest passes to `inner`).
/// It takes no subscriptions: the test sends the bridge nothing.
class SlowBus final : public Bus {
 public:
  SlowBus(LcmBus& inner, std::string slow_channel, int64_t publish_cost_us)
      : inner_(inner), slow_channel_(std::move(slow_channel)), publish_cost_us_(publish_cost_us) {}
  bool slow = false;
  int handle_for(int64_t timeout_us) override { return inner_.handle_for(timeout_us); }
  [[nodiscard]] int64_t now_us() const override { return inner_.now_us(); }
  [[nodiscard]] int64_t wall_us() const override { return inner_.wall_us(); }
  [[nodiscard]] const std::string& url() const override { return inner_.url(); }
  [[nodiscard]] int fileno() const override { return inner_.fileno(); }

 protected:
  void subscribe_raw(const std::string& /*channel*/, RawHandler /*handler*/) override {}
  int publish_raw(const std::string& channel, const uint8_t* data, std::size_t size) override {
    if (slow && channel == slow_channel_) {
      const int64_t until = thread_cpu_us() + publish_cost_us_;
      while (thread_cpu_us() < until) {
      }
    }
    return inner_.forward(channel, data, size) ? 0 : -1;
  }

 private:
  LcmBus& inner_;
  std::string slow_channel_;
  int64_t publish_cost_us_;
};

TEST(BridgeNode, ABridgeThatFallsBehindTheBoardsStreamStillSendsItsHeartbeats) {
  // 400 us per SENSOR against a tick of 200 us: the device is readable after every read, for
  // good. A bridge that read until it was not (or 64 reads of 4 kB, ~1 s here) sent no
  // heartbeat meanwhile, and the board, hearing nothing for its timeout, faulted: the CI run of
  // scripts/demo --board emu on a loaded machine. Behind or not, a pass of the bridge costs
  // about its 2 ms budget (checked in CPU time, which a busy test host does not inflate), and
  // the heartbeats go out. The board's timeout is 0.2 s, not the default 20 ms, so that a test
  // host busy with another test does not fault the board by holding this thread.
  Scratch dir;
  EmuOptions eo;
  eo.link_path = dir.path + "/board";
  SystemConfig c = emu_config(30.0);
  c.board.heartbeat_timeout_s = 0.2;
  EmuThread emu(c, eo);
  LcmBus inner("memq://");
  const Channels ch{"B8_"};
  SlowBus bus(inner, ch.sensor(), 400);
  BridgeOptions bo;
  bo.device = eo.link_path;
  BridgeNode bridge(c, bus, ch, bo);
  ASSERT_TRUE(poll_until(bridge, 5.0, [&] { return bridge.state() == LinkState::kReady; })) << bridge.state_text();
  bus.slow = true;
  int64_t longest_pass_us = 0;
  for (const int64_t until = monotonic_us() + 2000000; monotonic_us() < until;) {
    const int64_t before = thread_cpu_us();
    bridge.poll_once(2000);
    longest_pass_us = std::max(longest_pass_us, thread_cpu_us() - before);
  }
  const bridge_status_t b = bridge.bridge_status();
  emu.stop();
  // 2 ms of decoding, the frame that crosses it (0.4 ms) and the rest of the pass.
  EXPECT_LT(longest_pass_us, 5000);
  // The premise: this bridge did fall behind (the board's transmit ring overflowed).
  EXPECT_GT(b.seq_gaps, 500) << "a bridge that kept up does not test this";
  EXPECT_EQ(b.reconnects, 0);
  const std::string summary = emu.emu().summary_json();
  EXPECT_NE(summary.find("\"board_heartbeat_misses\": 0"), std::string::npos) << summary;
  EXPECT_EQ(emu.emu().board().faults() & controller::fault::kHostLost, 0U);
}

TEST(BridgeNode, RefusesABoardWithAnotherBuildOrThatRefusesTheConfig) {
  Scratch dir;
  EmuOptions eo;
  eo.link_path = dir.path + "/board";
  SystemConfig c = emu_config(0.6);
  c.plant_sim.startup_timeout_s = 1.0;
  EmuThread emu(c, eo);
  LcmBus bus("memq://");
  const Channels ch{"B3_"};
  BridgeOptions bo;
  bo.device = eo.link_path;
  bo.expect_build = eo.firmware_build + 1;
  {
    BridgeNode bridge(c, bus, ch, bo);
    ASSERT_TRUE(poll_until(bridge, 5.0, [&] { return bridge.state() == LinkState::kRefused; })) << bridge.state_text();
    EXPECT_NE(bridge.state_text().find("expected"), std::string::npos) << bridge.state_text();
  }
  SystemConfig unstable = c;
  unstable.controller.kp_acc_kg = -40.0;
  bo.expect_build = 0;
  BridgeNode bridge(unstable, bus, ch, bo);
  ASSERT_TRUE(poll_until(bridge, 5.0, [&] { return bridge.state() == LinkState::kRefused; })) << bridge.state_text();
  EXPECT_NE(bridge.state_text().find("stability"), std::string::npos) << bridge.state_text();
  emu.stop();
}

// The agnostic estimator: the bridge sends its calibration (MODEL) before the CONFIG and is
// READY on the fingerprint of both; a calibration the board cannot take (a velocity scale that
// rounds to 0 in float) is refused naming the key.
TEST(BridgeNode, SendsTheAgnosticModelsCalibrationAndSaysWhichKeyTheBoardRefused) {
  Scratch dir;
  EmuOptions eo;
  eo.link_path = dir.path + "/board";
  SystemConfig c = emu_config(0.8);
  c.estimator.model = "agnostic";
  c.controller.signal_source = "sensor";
  EmuThread emu(c, eo);
  LcmBus bus("memq://");
  const Channels ch{"B6_"};
  BridgeOptions bo;
  bo.device = eo.link_path;
  {
    BridgeNode bridge(c, bus, ch, bo);
    ASSERT_TRUE(poll_until(bridge, 5.0, [&] { return bridge.state() == LinkState::kReady; })) << bridge.state_text();
    EXPECT_EQ(
        bridge.bridge_status().board_fingerprint,
        static_cast<int64_t>(link::config_fingerprint(hw_bridge::config_payload(c), hw_bridge::model_payload(c))));
  }
  SystemConfig tiny = c;
  tiny.calibration.coulomb_velocity_m_per_s = 1e-60;  // > 0 for the host, 0 in float
  BridgeNode bridge(tiny, bus, ch, bo);
  ASSERT_TRUE(poll_until(bridge, 5.0, [&] { return bridge.state() == LinkState::kRefused; })) << bridge.state_text();
  EXPECT_NE(bridge.state_text().find("MODEL"), std::string::npos) << bridge.state_text();
  EXPECT_NE(bridge.state_text().find("calibration.coulomb_velocity_m_per_s"), std::string::npos) << bridge.state_text();
  emu.stop();
}

/// Whether any CONTROLLER_STATUS heard so far had `mode`.
bool mode_seen(const Heard& heard, int8_t mode) {
  return std::any_of(heard.controller.begin(), heard.controller.end(),
                     [mode](const controller_status_t& s) { return s.mode == mode; });
}

/// An emulated board that resets itself `reset_at_s` into its run (its loop starts again,
/// unconfigured), launched with `controller.autostart` as the simulation scripts do, and what
/// the bridge publishes about it on `prefix`'s channels.
struct ResettingBoard {
  ResettingBoard(double reset_at_s, double duration_s, const std::string& prefix)
      : options(reset_options(dir, reset_at_s)),
        config(autostart_config(duration_s)),
        emu(config, options),
        ch{prefix} {
    listen(bus, heard, ch);
    bridge_options.device = options.link_path;
  }
  static EmuOptions reset_options(const Scratch& dir, double reset_at_s) {
    EmuOptions o;
    o.link_path = dir.path + "/board";
    o.reset_at_s = reset_at_s;
    return o;
  }
  static SystemConfig autostart_config(double duration_s) {
    SystemConfig c = emu_config(duration_s);
    c.controller.autostart = true;
    return c;
  }
  Scratch dir;
  EmuOptions options;
  SystemConfig config;
  EmuThread emu;
  LcmBus bus{"memq://"};
  Channels ch;
  Heard heard;
  BridgeOptions bridge_options;
};

// controller.autostart arms the board once, at the launch: a board that resets mid-run (a
// watchdog reset, a brown-out) comes back unconfigured at zero force, the bridge configures it
// again, and it stays DISABLED until a request.
TEST(BridgeNode, ABoardThatResetsMidRunIsConfiguredAgainButOnlyARequestArmsIt) {
  ResettingBoard rig(0.5, 1.5, "B9_");
  BridgeNode bridge(rig.config, rig.bus, rig.ch, rig.bridge_options);
  ASSERT_TRUE(poll_until(bridge, 5.0, [&] { return bridge.state() == LinkState::kReady; })) << bridge.state_text();
  const int64_t first_stream = bridge.bridge_status().board_stream_id;
  ASSERT_TRUE(poll_until(bridge, 2.0, [&] { return mode_seen(rig.heard, actuator_cmd_t::MODE_FULL); }))
      << "the autostart did not arm the board";
  // The reset: a new stream, configured again (READY), and from then on DISABLED only.
  ASSERT_TRUE(poll_until(bridge, 3.0, [&] {
    return bridge.bridge_status().board_stream_id != first_stream && bridge.state() == LinkState::kReady;
  })) << bridge.state_text();
  rig.heard.controller.clear();
  (void)poll_until(bridge, 0.4, [] { return false; });
  ASSERT_FALSE(rig.heard.controller.empty());
  EXPECT_FALSE(mode_seen(rig.heard, actuator_cmd_t::MODE_FULL)) << "the restarted board armed without a request";
  EXPECT_TRUE(mode_seen(rig.heard, actuator_cmd_t::MODE_DISABLED));
  rig.emu.stop();
  EXPECT_EQ(rig.emu.emu().board_resets(), 1);
  EXPECT_TRUE(rig.emu.emu().board().configured());
  EXPECT_EQ(rig.emu.emu().board().mode(), controller::Mode::kDisabled);
}

// ... and a bridge started again after such a reset (its CONFIG with autostart again) finds the
// board holding the CONFIG without it: READY, and still DISABLED until a request.
TEST(BridgeNode, ABridgeRestartedAfterABoardResetDoesNotArmTheBoardEither) {
  ResettingBoard rig(0.3, 2.0, "B10_");
  {
    BridgeNode first(rig.config, rig.bus, rig.ch, rig.bridge_options);
    ASSERT_TRUE(poll_until(first, 5.0, [&] { return first.state() == LinkState::kReady; })) << first.state_text();
    const int64_t stream = first.bridge_status().board_stream_id;
    ASSERT_TRUE(poll_until(first, 3.0, [&] {
      return first.bridge_status().board_stream_id != stream && first.state() == LinkState::kReady;
    })) << first.state_text();
  }
  rig.heard.controller.clear();
  BridgeNode second(rig.config, rig.bus, rig.ch, rig.bridge_options);
  ASSERT_TRUE(poll_until(second, 5.0, [&] { return second.state() == LinkState::kReady; })) << second.state_text();
  (void)poll_until(second, 0.4, [] { return false; });
  ASSERT_FALSE(rig.heard.controller.empty());
  EXPECT_FALSE(mode_seen(rig.heard, actuator_cmd_t::MODE_FULL))
      << "a restarted bridge armed the board without a request";
  rig.emu.stop();
  EXPECT_EQ(rig.emu.emu().board_resets(), 1);
  EXPECT_EQ(rig.emu.emu().board().mode(), controller::Mode::kDisabled);
}

// The emulator's summary covers every board of the run: a heartbeat miss of the board before the
// reset is still counted after it (it covered only the last board).
TEST(BridgeNode, TheEmulatorsSummaryCountsTheBoardsBeforeAReset) {
  // The reset comes late enough (1.2 s) that READY, the autostart and the pause all come first
  // on a loaded machine.
  ResettingBoard rig(1.2, 2.5, "B11_");
  BridgeNode bridge(rig.config, rig.bus, rig.ch, rig.bridge_options);
  ASSERT_TRUE(poll_until(bridge, 5.0, [&] { return bridge.state() == LinkState::kReady; })) << bridge.state_text();
  const int64_t first_stream = bridge.bridge_status().board_stream_id;
  ASSERT_TRUE(poll_until(bridge, 2.0, [&] { return mode_seen(rig.heard, actuator_cmd_t::MODE_FULL); }));
  std::this_thread::sleep_for(std::chrono::milliseconds(80));  // no heartbeat for 4 timeouts: a miss
  ASSERT_TRUE(poll_until(bridge, 3.0, [&] { return bridge.bridge_status().board_stream_id != first_stream; }))
      << "the board did not reset";
  rig.emu.stop();
  const std::string summary = rig.emu.emu().summary_json();
  const auto misses = summary.find("\"board_heartbeat_misses\": ");
  ASSERT_NE(misses, std::string::npos) << summary;
  // More than the board after the reset missed by itself: the miss before it is in the sum.
  EXPECT_GT(std::stoll(summary.substr(misses + 26)),
            static_cast<long long>(rig.emu.emu().board().status(0).heartbeat_misses))
      << summary;
  EXPECT_NE(summary.find("\"board_resets\": 1"), std::string::npos) << summary;
}

TEST(BridgeNode, SaysWhenTheBoardSpeaksAnotherProtocolVersion) {
  // A "board" on a pty whose frames carry version 2 with a valid CRC.
  int master = -1, slave = -1;
  char name[256] = {};
  ASSERT_EQ(::openpty(&master, &slave, name, nullptr, nullptr), 0);
  Scratch dir;
  const std::string path = dir.path + "/board";
  ASSERT_EQ(::symlink(name, path.c_str()), 0);
  constexpr std::size_t kPayload = link::wire_size<link::StatusPayload>();
  uint8_t raw[link::kHeaderSize + kPayload + link::kCrcSize] = {};
  raw[0] = link::kProtocolVersion + 1;  // another version
  raw[1] = static_cast<uint8_t>(link::FrameType::kStatus);
  raw[2] = static_cast<uint8_t>(kPayload);
  const uint32_t crc = link::crc32c(raw, link::kHeaderSize + kPayload);
  for (std::size_t i = 0; i < 4; ++i) raw[link::kHeaderSize + kPayload + i] = static_cast<uint8_t>(crc >> (8 * i));
  uint8_t wire[link::kMaxWireSize] = {};
  const std::size_t n = link::cobs_encode(raw, sizeof raw, wire + 1, sizeof wire - 2);
  ASSERT_GT(n, 0U);
  const std::size_t wire_size = n + 2;  // wire[0] and wire[n + 1] are the delimiters
  LcmBus bus("memq://");
  BridgeOptions bo;
  bo.device = path;
  BridgeNode bridge(SystemConfig{}, bus, Channels{"B4_"}, bo);
  const bool refused = poll_until(bridge, 3.0, [&] {
    (void)!::write(master, wire, wire_size);
    return bridge.state() == LinkState::kRefused;
  });
  EXPECT_TRUE(refused) << bridge.state_text();
  EXPECT_NE(bridge.state_text().find("another link protocol"), std::string::npos) << bridge.state_text();
  ::close(master);
  ::close(slave);
}

TEST(BridgeNode, ABoardThatFallsSilentIsReconnected) {
  int master = -1, slave = -1;
  char name[256] = {};
  ASSERT_EQ(::openpty(&master, &slave, name, nullptr, nullptr), 0);  // a device that never speaks
  Scratch dir;
  const std::string path = dir.path + "/board";
  ASSERT_EQ(::symlink(name, path.c_str()), 0);
  LcmBus bus("memq://");
  BridgeOptions bo;
  bo.device = path;
  bo.link_timeout_s = 0.2;
  BridgeNode bridge(SystemConfig{}, bus, Channels{"B5_"}, bo);
  ASSERT_TRUE(poll_until(bridge, 1.0, [&] { return bridge.state() == LinkState::kConnecting; }));
  ASSERT_TRUE(poll_until(bridge, 2.0, [&] { return bridge.state() == LinkState::kDisconnected; }));
  EXPECT_NE(bridge.state_text().find("silent"), std::string::npos) << bridge.state_text();
  ASSERT_TRUE(poll_until(bridge, 2.0, [&] { return bridge.state() == LinkState::kConnecting; }));  // reopened
  EXPECT_GE(bridge.bridge_status().reconnects, 1);
  ::close(master);
  ::close(slave);
}

TEST(BridgeNode, ABoardThatRestartsIsConfiguredAgain) {
  // Two board loops behind one pty, the second one "after a reset": another stream id, no CONFIG.
  int master = -1, slave = -1;
  char name[256] = {};
  ASSERT_EQ(::openpty(&master, &slave, name, nullptr, nullptr), 0);
  termios tio{};
  ::tcgetattr(slave, &tio);
  ::cfmakeraw(&tio);
  ::tcsetattr(slave, TCSANOW, &tio);
  ::fcntl(master, F_SETFL, ::fcntl(master, F_GETFL) | O_NONBLOCK);
  Scratch dir;
  const std::string path = dir.path + "/board";
  ASSERT_EQ(::symlink(name, path.c_str()), 0);
  board::BoardLoop<float> first({1, 0x1111, 5000.0F});
  board::BoardLoop<float> second({1, 0x2222, 5000.0F});
  board::BoardLoop<float>* board = &first;
  uint32_t now_us = 0;
  const auto pump = [&] {  // one board tick: the host's bytes in, the board's out
    uint8_t b[4096];
    for (ssize_t n = ::read(master, b, sizeof b); n > 0; n = ::read(master, b, sizeof b)) {
      board->receive(b, static_cast<std::size_t>(n), now_us);
    }
    (void)board->tick(link::SensorBlock{}, now_us += 200);
    board::Outbox& out = board->outbox();
    const ssize_t n = ::write(master, out.data(), out.size());
    if (n > 0) out.consume(static_cast<std::size_t>(n));
  };
  LcmBus bus("memq://");
  BridgeOptions bo;
  bo.device = path;
  BridgeNode bridge(SystemConfig{}, bus, Channels{"B6_"}, bo);
  const auto run_until = [&](LinkState s) {
    for (int i = 0; i < 5000 && bridge.state() != s; ++i) {
      pump();
      bridge.poll_once(0);
    }
    return bridge.state() == s;
  };
  ASSERT_TRUE(run_until(LinkState::kReady)) << bridge.state_text();
  EXPECT_TRUE(first.configured());
  board = &second;  // the reset
  ASSERT_TRUE(run_until(LinkState::kConnecting)) << bridge.state_text();
  ASSERT_TRUE(run_until(LinkState::kReady)) << bridge.state_text();
  EXPECT_TRUE(second.configured());
  EXPECT_EQ(bridge.bridge_status().board_stream_id, 0x2222);
  ::close(master);
  ::close(slave);
}

}  // namespace
}  // namespace lucid::hw_bridge
