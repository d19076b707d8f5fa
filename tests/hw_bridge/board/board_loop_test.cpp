// SPDX-License-Identifier: MIT
// The board's loop against a fake host that speaks the codec and a simulated bench
// (plant_sim::Simulation): the handshake, CONFIG acceptance and refusal, requests only from the
// live session, stale frames dropped, heartbeat loss ramping the force to zero within the fault
// ramp, a NaN giving zero at once, both loop modes, the host-loop command timeout and force
// clamp, the request rate limit - and the closed loop on the board removing most of the
// interaction force, judged by the simulator's own truth.
#include "lucid/board/board_loop.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>
#include <vector>

#include "lucid/estimator/agnostic_setup.hpp"
#include "lucid/estimator/any_estimator.hpp"
#include "lucid/hw_bridge/config_payload.hpp"
#include "lucid/hw_bridge/emu/board_emu.hpp"
#include "lucid/plant_sim/sim_setup.hpp"
#include "lucid/plant_sim/simulation.hpp"

namespace lucid::board {
namespace {

using Loop = BoardLoop<float>;
constexpr uint32_t kSession = 0x5EED;
constexpr uint32_t kClient = 77;
constexpr Identity kId{0xB011D, 0xC0FFEE};

/// What the board said: every frame it put in its outbox, decoded.
struct Heard {
  std::vector<link::TelemetryPayload> telemetry;
  std::vector<uint32_t> telemetry_seq;
  std::vector<link::StatusPayload> status;
  std::vector<link::AckPayload> acks;
};

/// A host on the other end of the link: sends frames with a growing seq, reads the outbox.
class FakeHost {
 public:
  explicit FakeHost(Loop& board) : board_(board) {}

  template <class P>
  std::vector<uint8_t> frame(const P& p, uint32_t seq) {
    std::vector<uint8_t> wire(link::kMaxWireSize);
    wire.resize(link::encode_frame(p, seq, wire.data(), wire.size()));
    return wire;
  }
  template <class P>
  void send(const P& p) {
    const auto wire = frame(p, ++seq_);
    board_.receive(wire.data(), wire.size(), now_us_);
  }
  void heartbeat(uint32_t session = kSession) {
    link::HeartbeatPayload h{};
    h.session = session;
    h.host_time_us = now_us_;
    send(h);
  }
  void request(link::RequestAction a, controller::Mode m = controller::Mode::kDisabled, uint32_t session = kSession) {
    link::RequestPayload r{};
    r.session = session;
    r.client_session = kClient;
    r.action = static_cast<uint8_t>(a);
    r.mode = static_cast<uint8_t>(m);
    send(r);
  }
  /// Moves the board's outbox into `heard`.
  void drain() {
    Outbox& out = board_.outbox();
    for (std::size_t i = 0; i < out.size(); ++i) {
      if (decoder_.push(out.data()[i]) != link::DecodeStatus::kFrame) continue;
      link::TelemetryPayload t{};
      link::StatusPayload s{};
      link::AckPayload a{};
      if (link::decode_payload(decoder_, t)) {
        heard.telemetry.push_back(t);
        heard.telemetry_seq.push_back(decoder_.header().seq);
      } else if (link::decode_payload(decoder_, s)) {
        heard.status.push_back(s);
      } else if (link::decode_payload(decoder_, a)) {
        heard.acks.push_back(a);
      } else {
        ADD_FAILURE() << "the board sent frame type " << int{decoder_.header().type};
      }
    }
    out.consume(out.size());
  }
  [[nodiscard]] link::AckPayload last_ack() {
    drain();
    EXPECT_FALSE(heard.acks.empty());
    return heard.acks.empty() ? link::AckPayload{} : heard.acks.back();
  }
  uint32_t now_us_ = 1000;
  uint32_t seq_ = 0;
  Heard heard;

 private:
  Loop& board_;
  link::FrameDecoder decoder_;
};

link::SensorBlock at_rest() {
  link::SensorBlock s{};
  s.valid = static_cast<uint16_t>(sensor_bit::kXr | sensor_bit::kXdR | sensor_bit::kXddR | sensor_bit::kFr |
                                  sensor_bit::kXh | sensor_bit::kXdH | sensor_bit::kXddH);
  s.fresh = s.valid;
  return s;
}

SystemConfig bench_config(const char* loop = "board") {
  SystemConfig c;
  c.board.loop = loop;
  return c;
}

/// One board tick per 200 us of host time.
float tick(Loop& board, FakeHost& host, const link::SensorBlock& s = at_rest()) {
  host.now_us_ += 200;
  return board.tick(s, host.now_us_);
}

void configure(Loop& board, FakeHost& host, const SystemConfig& c = bench_config()) {
  host.heartbeat();
  host.send(hw_bridge::config_payload(c));
  ASSERT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
  ASSERT_TRUE(board.configured());
}

void arm_and_run(Loop& board, FakeHost& host, controller::Mode m) {
  for (int i = 0; i < 5; ++i) (void)tick(board, host);  // a sample and a healthy estimate first
  host.heartbeat();
  host.request(link::RequestAction::kArm);
  ASSERT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
  host.request(link::RequestAction::kRun, m);
  ASSERT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
  ASSERT_EQ(board.mode(), m);
}

/// `ticks` ticks of `s` with a heartbeat every 20: FF fades in to m_r xdd_h. The last force.
float push_for(Loop& board, FakeHost& host, const link::SensorBlock& s, int ticks) {
  float f = 0.0F;
  for (int i = 0; i < ticks; ++i) {
    if (i % 20 == 0) host.heartbeat();
    f = tick(board, host, s);
  }
  return f;
}

TEST(BoardLoop, UnconfiguredItCommandsZeroAndTakesNoRequests) {
  Loop board(kId);
  FakeHost host(board);
  for (int i = 0; i < 200; ++i) EXPECT_EQ(tick(board, host), 0.0F);
  host.drain();
  EXPECT_EQ(host.heard.telemetry.size(), 200U / Loop::kUnconfiguredDecimation);
  host.request(link::RequestAction::kArm);  // no heartbeat yet: no live session
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kWrongSession));
  host.heartbeat();
  host.request(link::RequestAction::kArm);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kNoConfig));
  EXPECT_EQ(board.mode(), controller::Mode::kDisabled);
}

TEST(BoardLoop, TheHandshakeSaysBuildAndConfigFingerprint) {
  Loop board(kId);
  FakeHost host(board);
  host.heartbeat();
  (void)tick(board, host);  // the first heartbeat of a session is answered with STATUS at once
  host.drain();
  ASSERT_FALSE(host.heard.status.empty());
  EXPECT_EQ(host.heard.status.back().firmware_build, kId.firmware_build);
  EXPECT_EQ(host.heard.status.back().stream_id, kId.stream_id);
  EXPECT_EQ(host.heard.status.back().config_fingerprint, 0U);
  EXPECT_EQ(host.heard.status.back().session, kSession);
  const link::ConfigPayload c = hw_bridge::config_payload(bench_config());
  host.send(c);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
  (void)tick(board, host);
  host.drain();
  EXPECT_EQ(host.heard.status.back().config_fingerprint, link::payload_crc(c));
  EXPECT_NE(link::payload_crc(c), 0U);
}

TEST(BoardLoop, ARefusedConfigKeepsTheOneInForceAndNoneIsTakenWhileArmed) {
  Loop board(kId);
  FakeHost host(board);
  configure(board, host);
  const uint32_t before = board.status(0).config_fingerprint;
  link::ConfigPayload bad = hw_bridge::config_payload(bench_config());
  bad.kp_acc_kg = -40.0F;
  host.send(bad);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kUnstable));
  EXPECT_EQ(board.status(0).config_fingerprint, before);
  arm_and_run(board, host, controller::Mode::kFull);
  host.send(hw_bridge::config_payload(bench_config()));
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kWrongState));
  EXPECT_EQ(board.mode(), controller::Mode::kFull);
}

TEST(BoardLoop, RequestsOnlyFromTheLiveSessionAndNeverTwice) {
  Loop board(kId);
  FakeHost host(board);
  configure(board, host);
  for (int i = 0; i < 5; ++i) (void)tick(board, host);
  host.request(link::RequestAction::kArm, controller::Mode::kDisabled, kSession + 1);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kWrongSession));
  EXPECT_EQ(board.mode(), controller::Mode::kDisabled);
  // A recorded ARM frame, replayed byte for byte after a DISARM: dropped as stale.
  link::RequestPayload arm{};
  arm.session = kSession;
  arm.client_session = kClient;
  arm.action = static_cast<uint8_t>(link::RequestAction::kArm);
  const auto recorded = host.frame(arm, ++host.seq_);
  board.receive(recorded.data(), recorded.size(), host.now_us_);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
  host.request(link::RequestAction::kDisarm);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
  const std::size_t acks = host.heard.acks.size();
  board.receive(recorded.data(), recorded.size(), host.now_us_);
  host.drain();
  EXPECT_EQ(host.heard.acks.size(), acks);  // not even answered
  EXPECT_EQ(board.stale_frames(), 1U);
  EXPECT_EQ(board.mode(), controller::Mode::kDisabled);
}

TEST(BoardLoop, ASupervisorRefusalComesBackWithItsReason) {
  Loop board(kId);
  FakeHost host(board);
  configure(board, host);
  for (int i = 0; i < 5; ++i) (void)tick(board, host);
  host.request(link::RequestAction::kRun, controller::Mode::kFull);  // not armed
  const link::AckPayload a = host.last_ack();
  EXPECT_EQ(a.reason, static_cast<uint8_t>(link::AckReason::kRefused));
  EXPECT_EQ(a.detail, static_cast<int32_t>(controller::Refusal::kNotArmed));
  link::RequestPayload gains{};
  gains.session = kSession;
  gains.client_session = kClient;
  gains.action = static_cast<uint8_t>(link::RequestAction::kSetGains);
  gains.robot_mass_kg = 8.0F;
  gains.kp_acc_kg = -40.0F;  // unstable
  host.send(gains);
  EXPECT_EQ(host.last_ack().detail, static_cast<int32_t>(controller::Refusal::kUnstableGains));
  gains.kp_acc_kg = NAN;
  host.send(gains);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kNonFinite));
}

TEST(BoardLoop, AFloodOfRequestsIsRateLimited) {
  Loop board(kId);
  FakeHost host(board);
  configure(board, host);
  int limited = 0;
  for (int i = 0; i < 200; ++i) {
    host.request(link::RequestAction::kSetForceTarget);
    limited += host.last_ack().reason == static_cast<uint8_t>(link::AckReason::kRateLimited) ? 1 : 0;
  }
  EXPECT_GE(limited, 200 - static_cast<int>(Loop::kRequestBurst));
  EXPECT_EQ(board.status(0).requests_dropped, static_cast<uint32_t>(limited));
}

TEST(BoardLoop, AFloodOfRequestsNeverStarvesADisarm) {
  Loop board(kId);
  FakeHost host(board);
  configure(board, host);
  arm_and_run(board, host, controller::Mode::kFF);
  for (int i = 0; i < 100; ++i) host.request(link::RequestAction::kSetForceTarget);
  ASSERT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kRateLimited));
  host.request(link::RequestAction::kDisarm);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
  EXPECT_EQ(board.mode(), controller::Mode::kDisabled);
}

TEST(BoardLoop, HeartbeatLossRampsTheForceToZeroWithinTheFaultRamp) {
  SystemConfig c = bench_config();
  Loop board(kId);
  FakeHost host(board);
  configure(board, host, c);
  arm_and_run(board, host, controller::Mode::kFF);
  link::SensorBlock pushing = at_rest();
  pushing.xdd_h = 2.0F;  // FF: f = m_r xdd_h, a steady force once faded in
  const int ramp_ticks = static_cast<int>(c.controller.mode_ramp_s * c.loop.rate_hz) + 10;
  float f = push_for(board, host, pushing, ramp_ticks);
  ASSERT_GT(std::fabs(f), 1.0F);
  // Silence: alive for heartbeat_timeout, then FAULT and a ramp of at most fault_ramp_s.
  const int timeout_ticks = static_cast<int>(std::lround(c.board.heartbeat_timeout_s * c.loop.rate_hz));
  const int fault_ticks = static_cast<int>(std::lround(c.controller.fault_ramp_s * c.loop.rate_hz));
  int zero_at = -1;
  float previous = f;
  for (int i = 0; i < timeout_ticks + fault_ticks + 20; ++i) {
    f = tick(board, host, pushing);
    if (board.mode() == controller::Mode::kFault) {
      EXPECT_LE(std::fabs(f), std::fabs(previous) + 1e-6F) << i;
    }
    previous = f;
    if (f == 0.0F && zero_at < 0) zero_at = i;
  }
  EXPECT_EQ(board.mode(), controller::Mode::kFault);
  EXPECT_NE(board.faults() & controller::fault::kHostLost, 0U);
  ASSERT_GE(zero_at, timeout_ticks - 20);  // the last heartbeat was up to 19 ticks before the silence
  EXPECT_LE(zero_at, timeout_ticks + fault_ticks + 1);
  // Requests from the old session after the silence: refused until a heartbeat.
  host.drain();
  const std::size_t acks = host.heard.acks.size();
  host.request(link::RequestAction::kReset);
  host.drain();
  EXPECT_EQ(host.heard.acks.size(), acks + 1);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kWrongSession));
}

TEST(BoardLoop, ANonFiniteSensorValueGivesZeroAtOnce) {
  Loop board(kId);
  FakeHost host(board);
  configure(board, host);
  arm_and_run(board, host, controller::Mode::kFF);
  link::SensorBlock pushing = at_rest();
  pushing.xdd_h = 2.0F;
  ASSERT_GT(std::fabs(push_for(board, host, pushing, 2000)), 1.0F);
  pushing.xdd_h = NAN;
  EXPECT_EQ(tick(board, host, pushing), 0.0F);
  EXPECT_NE(board.faults() & controller::fault::kNanInput, 0U);
}

TEST(BoardLoop, AnAbsurdButFiniteSensorValueGivesZeroAtOnce) {
  SystemConfig c = bench_config();
  Loop board(kId);
  FakeHost host(board);
  configure(board, host, c);
  arm_and_run(board, host, controller::Mode::kFF);
  link::SensorBlock pushing = at_rest();
  pushing.xdd_h = 2.0F;
  ASSERT_GT(std::fabs(push_for(board, host, pushing, 2000)), 1.0F);
  pushing.xdd_h = static_cast<float>(10.0 * c.controller.max_acceleration_m_per_s2);  // no human accelerates so
  EXPECT_EQ(tick(board, host, pushing), 0.0F);
  EXPECT_EQ(board.mode(), controller::Mode::kFault);
}

TEST(BoardLoop, HostLoopAppliesTheHostsCommandsClampedAndZeroWhenTheyStop) {
  SystemConfig c = bench_config("host");
  Loop board(kId);
  FakeHost host(board);
  configure(board, host, c);
  arm_and_run(board, host, controller::Mode::kFull);
  link::HostCommandPayload cmd{};
  cmd.session = kSession;
  const auto command = [&](float f_n, uint32_t for_tick) {
    cmd.f_cmd = f_n;
    cmd.tick = for_tick;
    host.send(cmd);
  };
  // Answering tick k-1 acts at tick k.
  command(3.0F, static_cast<uint32_t>(board.ticks() - 1));
  EXPECT_EQ(tick(board, host), 3.0F);
  command(1e6F, static_cast<uint32_t>(board.ticks() - 1));  // clamped to the force limit
  EXPECT_EQ(tick(board, host), static_cast<float>(c.actuator.force_limit_n));
  command(5.0F, static_cast<uint32_t>(board.ticks() + 10));  // a tick not sent yet: refused
  EXPECT_EQ(tick(board, host), static_cast<float>(c.actuator.force_limit_n));
  EXPECT_EQ(board.commands(CommandGate::Verdict::kFutureSeq), 1);
  cmd.session = kSession + 1;  // another link session: refused outright
  command(5.0F, static_cast<uint32_t>(board.ticks() - 1));
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kWrongSession));
  cmd.session = kSession;
  // No new command: zero after the command timeout.
  const int timeout_ticks = static_cast<int>(std::lround(c.actuator.command_timeout_s * c.loop.rate_hz));
  int zero_after = -1;
  for (int i = 0; i < timeout_ticks + 5; ++i) {
    if (tick(board, host) == 0.0F && zero_after < 0) zero_after = i;
  }
  EXPECT_GE(zero_after, 0);
  EXPECT_LE(zero_after, timeout_ticks);
  EXPECT_GT(board.status(0).watchdog_zero_ticks, 0U);
  // In board-loop mode a HOST_COMMAND is refused.
  Loop board2(kId);
  FakeHost host2(board2);
  configure(board2, host2);
  cmd.tick = 0;
  host2.send(cmd);
  EXPECT_EQ(host2.last_ack().reason, static_cast<uint8_t>(link::AckReason::kWrongMode));
}

TEST(BoardLoop, ANewHostSessionWhileEngagedFaultsAndNoConfigClearsAFault) {
  Loop board(kId);
  FakeHost host(board);
  configure(board, host);
  arm_and_run(board, host, controller::Mode::kFF);
  host.heartbeat(kSession + 7);  // a second (or restarted) host
  (void)tick(board, host);
  EXPECT_EQ(board.mode(), controller::Mode::kFault);
  EXPECT_NE(board.faults() & controller::fault::kHostLost, 0U);
  host.drain();
  host.send(hw_bridge::config_payload(bench_config()));
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kWrongState));
  EXPECT_EQ(board.mode(), controller::Mode::kFault);
  host.request(link::RequestAction::kReset, controller::Mode::kDisabled, kSession + 7);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
  for (int i = 0; i < 5; ++i) (void)tick(board, host);
  host.send(hw_bridge::config_payload(bench_config()));
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
}

TEST(BoardLoop, AConfigForAnotherLoopRateIsRefused) {
  Loop board(kId);
  FakeHost host(board);
  host.heartbeat();
  SystemConfig c = bench_config();
  c.loop.rate_hz = 1000.0;  // every timeout would be counted in the wrong ticks
  host.send(hw_bridge::config_payload(c));
  const link::AckPayload a = host.last_ack();
  EXPECT_EQ(a.reason, static_cast<uint8_t>(link::AckReason::kOutOfRange));
  EXPECT_EQ(a.detail, kLoopRateField);
  EXPECT_FALSE(board.configured());
}

TEST(BoardLoop, ASilentHostCancelsAPendingAutostart) {
  SystemConfig c = bench_config();
  c.controller.autostart = true;
  Loop board(kId);
  FakeHost host(board);
  configure(board, host, c);
  link::SensorBlock blind = at_rest();
  blind.valid = 0;  // no robot position: the estimator cannot start, so no autostart yet
  blind.fresh = 0;
  const int timeout_ticks = static_cast<int>(std::lround(c.board.heartbeat_timeout_s * c.loop.rate_hz));
  for (int i = 0; i < timeout_ticks + 5; ++i) (void)tick(board, host, blind);
  EXPECT_FALSE(board.host_alive());
  for (int i = 0; i < 100; ++i) EXPECT_EQ(tick(board, host), 0.0F);  // healthy inputs, no host: no arming
  EXPECT_EQ(board.mode(), controller::Mode::kDisabled);
}

TEST(BoardLoop, HostLoopFaultRampsFromTheHostsForceAndANaNDuringTheRampZeroesIt) {
  SystemConfig c = bench_config("host");
  Loop board(kId);
  FakeHost host(board);
  configure(board, host, c);
  arm_and_run(board, host, controller::Mode::kFull);
  link::HostCommandPayload cmd{};
  cmd.session = kSession;
  float f = 0.0F;
  for (int i = 0; i < 10; ++i) {
    cmd.f_cmd = 40.0F;
    cmd.tick = static_cast<uint32_t>(board.ticks() - 1);
    host.send(cmd);
    f = tick(board, host);
  }
  ASSERT_EQ(f, 40.0F);
  const int timeout_ticks = static_cast<int>(std::lround(c.board.heartbeat_timeout_s * c.loop.rate_hz));
  for (int i = 0; i < timeout_ticks + 3; ++i) {  // commands keep coming, heartbeats do not
    cmd.tick = static_cast<uint32_t>(board.ticks() - 1);
    host.send(cmd);
    f = tick(board, host);
    host.drain();
  }
  ASSERT_EQ(board.mode(), controller::Mode::kFault);
  EXPECT_GT(f, 0.0F);  // ramping down from the host's 40 N, not stepping
  EXPECT_LT(f, 40.0F);
  host.drain();
  EXPECT_NE(host.heard.telemetry.back().flags & board_flag::kCommandTimeout, 0U);  // the host restarts from zero
  link::SensorBlock bad = at_rest();
  bad.xdd_h = NAN;
  EXPECT_EQ(tick(board, host, bad), 0.0F);
  EXPECT_EQ(tick(board, host), 0.0F);
}

TEST(BoardLoop, SeqWrapsAt32BitsAndAFullOutboxStillAnswers) {
  Loop board(kId);
  FakeHost host(board);
  host.seq_ = 0xFFFFFFF0U;
  configure(board, host);
  for (int i = 0; i < 40; ++i) host.heartbeat();  // across 2^32
  EXPECT_EQ(board.stale_frames(), 0U);
  EXPECT_TRUE(board.host_alive());
  // Nobody drains the link: telemetry fills the outbox, the control reserve keeps room for answers.
  for (int i = 0; i < 500; ++i) (void)tick(board, host);
  EXPECT_GT(board.status(0).tx_dropped, 0U);
  host.heartbeat();
  host.request(link::RequestAction::kDisarm);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
}

/// TELEMETRY goes out on the ticks k with k % decimation == 0 (its seq is k), whatever
/// decimation is in force and however often it changes: unconfigured for 124 ticks, then CONFIGs
/// of 3, 7, 1 and 3 again, each 3 and 7 taking effect at a tick that is not a multiple of it
/// (124, 177, 286).
TEST(BoardLoop, TelemetryIsSentOnTheTicksThatAreMultiplesOfTheDecimationInForce) {
  Loop board(kId);
  FakeHost host(board);
  std::vector<uint32_t> expected;
  int64_t k = 0;
  const auto run = [&](uint32_t decimation, int ticks) {
    for (int i = 0; i < ticks; ++i, ++k) {
      if (k % decimation == 0) expected.push_back(static_cast<uint32_t>(k));
      (void)tick(board, host);
      host.drain();  // a full outbox would drop frames
    }
  };
  run(Loop::kUnconfiguredDecimation, 124);
  for (const auto& [decimation, ticks] : {std::pair{3, 53}, std::pair{7, 57}, std::pair{1, 52}, std::pair{3, 53}}) {
    ASSERT_TRUE(decimation == 1 || k % decimation != 0) << "tick " << k;
    SystemConfig c = bench_config();
    c.board.telemetry_decimation = decimation;
    configure(board, host, c);
    run(static_cast<uint32_t>(decimation), ticks);
  }
  EXPECT_EQ(board.status(0).tx_dropped, 0U);
  EXPECT_EQ(host.heard.telemetry_seq, expected);
}

TEST(BoardLoop, TheClosedLoopOnTheBoardRemovesMostOfTheInteractionForce) {
  // The simulator's truth, passive and under the board's control: the same code as the
  // firmware, in float, at 5 kHz, no load cell.
  const auto run = [](bool controlled) {
    SystemConfig c = bench_config();
    c.controller.autostart = controlled;
    Loop board(kId);
    FakeHost host(board);
    configure(board, host, c);
    plant_sim::Simulation sim(plant_sim::simulation_params(c));
    double sum_sq = 0.0;
    int n = 0;
    const int ticks = static_cast<int>(3.0 * c.loop.rate_hz);
    for (int k = 0; k < ticks; ++k) {
      if (k % 20 == 0) host.heartbeat();
      const plant_sim::Measured m = sim.measure();
      const link::SensorBlock s = hw_bridge::sensor_block(m);
      const float f = tick(board, host, s);
      if (k * 2 > ticks) {
        const double fi = sim.truth().out.f_i;
        sum_sq += fi * fi;
        ++n;
      }
      sim.advance(static_cast<double>(f));
      host.drain();
      host.heard = Heard{};
    }
    EXPECT_EQ(board.mode(), controlled ? controller::Mode::kFull : controller::Mode::kDisabled);
    return std::sqrt(sum_sq / n);
  };
  const double passive = run(false);
  const double controlled = run(true);
  EXPECT_GT(passive, 1.0);
  EXPECT_LT(controlled / passive, 0.03) << controlled << " N vs " << passive << " N";
}

uint32_t g_fake_cycles = 0;
/// A cycle counter that advances 1000 cycles per read.
uint32_t fake_counter() { return g_fake_cycles += 1000U; }

// STATUS part_cycles_mean: each part's cycles per counted tick, the driver's parts with the
// loop's own; a step that did not tick and the tick that took a CONFIG are not counted.
TEST(BoardLoop, ATicksPartsAreTimedApartAndAveragedOverTheCountedTicks) {
  Loop board(kId);
  FakeHost host(board);
  board.set_cycle_counter(&fake_counter);
  configure(board, host);
  board.part_cycles(link::kPartReceive, 77);  // the CONFIG's step: counted apart
  (void)tick(board, host);
  board.loop_cycles(190000, 33600, 2);
  for (int i = 0; i < 10; ++i) {
    board.part_cycles(link::kPartReceive, 300);
    (void)tick(board, host);
    board.part_cycles(link::kPartTransmit, 50);
    board.loop_cycles(5000, 33600, 2);
  }
  board.part_cycles(link::kPartReceive, 99999);  // a lockstep wait: no tick
  board.loop_cycles(99999, 33600, 2, /*tick=*/false);
  const link::StatusPayload s = board.status(0);
  EXPECT_EQ(s.tick_cycles_mean, 5000U);
  EXPECT_EQ(s.config_cycles_max, 190000U);
  EXPECT_EQ(s.part_cycles_mean[link::kPartReceive], 300U);
  EXPECT_EQ(s.part_cycles_mean[link::kPartEstimator], 1000U);  // one read before, one after
  EXPECT_EQ(s.part_cycles_mean[link::kPartControl], 1000U);
  EXPECT_EQ(s.part_cycles_mean[link::kPartFrames], 1000U);
  EXPECT_EQ(s.part_cycles_mean[link::kPartTransmit], 50U);
  Loop untimed(kId);  // no counter: the loop's own parts read 0
  FakeHost other(untimed);
  configure(untimed, other);
  (void)tick(untimed, other);
  untimed.loop_cycles(100, 33600, 2);
  (void)tick(untimed, other);
  untimed.loop_cycles(100, 33600, 2);
  EXPECT_EQ(untimed.status(0).part_cycles_mean[link::kPartEstimator], 0U);
}

SystemConfig agnostic_config() {
  SystemConfig c = bench_config();
  c.estimator.model = "agnostic";
  c.controller.signal_source = "sensor";  // the agnostic model estimates no human motion
  return c;
}

TEST(BoardLoop, TheBoardsAgnosticConfigurationIsTheHostsFieldByField) {
  // Distinct, non-default values in every offset-tracking and variance field, so that a field
  // dropped or two swapped anywhere between params, MODEL and board_setup shows.
  SystemConfig c = agnostic_config();
  auto& cal = c.calibration;
  cal.session_offset_std_n = 2.5;
  cal.session_offset_dof = 3.0;
  cal.force_variance_scale = 2.25;
  cal.offset_tracking = true;
  cal.interaction_mean_n = 0.375;
  cal.interaction_noise_n2_s = 33.0;
  cal.interaction_noise_n2_s2 = 77.0;
  cal.offset_max_n = 12.0;
  cal.offset_forget_s = 90.0;
  const double dt = 1.0 / c.loop.rate_hz;
  const auto host = estimator::agnostic_config(c, dt);
  const auto board = agnostic_estimator_config<double>(hw_bridge::config_payload(c), hw_bridge::model_payload(c));
  const auto near = [](double a, double b) { return std::fabs(a - b) <= 1e-6 * std::max(1.0, std::fabs(b)); };
  EXPECT_TRUE(near(board.session_offset_std_n, host.session_offset_std_n));
  EXPECT_TRUE(near(board.session_offset_dof, host.session_offset_dof));
  EXPECT_TRUE(near(board.force_variance_scale, host.force_variance_scale));
  EXPECT_EQ(board.offset.enabled, host.offset.enabled);
  EXPECT_TRUE(near(board.offset.mean_n, host.offset.mean_n));
  EXPECT_TRUE(near(board.offset.noise_n2_s, host.offset.noise_n2_s));
  EXPECT_TRUE(near(board.offset.noise_n2_s2, host.offset.noise_n2_s2));
  EXPECT_TRUE(near(board.offset.max_n, host.offset.max_n));
  EXPECT_TRUE(near(board.offset.loss, host.offset.loss));
  EXPECT_TRUE(near(board.offset.dt_s, host.offset.dt_s));
  EXPECT_EQ(host.session_offset_dof, 3.0);
  EXPECT_EQ(host.offset.noise_n2_s2, 77.0);
}

TEST(BoardLoop, TheAgnosticModelNeedsItsModelAndTheFingerprintCoversBoth) {
  Loop board(kId);
  FakeHost host(board);
  const SystemConfig c = agnostic_config();
  const link::ConfigPayload config = hw_bridge::config_payload(c);
  link::ModelPayload model = hw_bridge::model_payload(c);
  host.heartbeat();
  host.send(config);  // no MODEL yet
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kNoModel));
  EXPECT_FALSE(board.configured());
  link::ModelPayload bad = model;
  bad.coulomb_velocity_m_per_s = std::nanf("");
  host.send(bad);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kNonFinite));
  EXPECT_EQ(host.last_ack().acked_type, static_cast<uint8_t>(link::FrameType::kModel));
  host.send(config);  // a refused MODEL is not held
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kNoModel));
  host.send(model);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
  host.send(config);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
  ASSERT_TRUE(board.configured());
  const uint32_t fingerprint = link::config_fingerprint(config, model);
  EXPECT_EQ(board.status(0).config_fingerprint, fingerprint);
  EXPECT_NE(fingerprint, link::payload_crc(config));
  // Another MODEL is held for the next CONFIG that names it: the fingerprint in force changes
  // only then, and a CONFIG naming another MODEL (a lost or refused one) is refused.
  model.coulomb_n += 1.0F;
  host.send(model);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
  EXPECT_EQ(board.status(0).config_fingerprint, fingerprint);
  host.send(config);  // names the first MODEL
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kNoModel));
  EXPECT_EQ(board.status(0).config_fingerprint, fingerprint);
  link::ConfigPayload renamed = config;
  renamed.model_crc = link::payload_crc(model);
  host.send(renamed);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
  EXPECT_EQ(board.status(0).config_fingerprint, link::config_fingerprint(renamed, model));
  EXPECT_EQ(config.model_crc, link::payload_crc(hw_bridge::model_payload(c)));
  // Armed, no MODEL is taken (as no CONFIG is).
  arm_and_run(board, host, controller::Mode::kFF);
  host.send(model);
  EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kWrongState));
  // A bench CONFIG's fingerprint is its own CRC, whatever MODEL is held.
  EXPECT_EQ(link::config_fingerprint(hw_bridge::config_payload(bench_config()), model),
            link::payload_crc(hw_bridge::config_payload(bench_config())));
}

TEST(BoardLoop, TheAgnosticModelOnTheBoardEstimatesAsTheHostsAndClosesTheLoop) {
  // The simulator's truth under the board's control with the agnostic model, and the host's
  // own estimator (lucid-estimator's, in double, from the same SystemConfig) on the same samples.
  const auto run = [](bool controlled, double* rms_vs_host, double* rms_error) {
    SystemConfig c = agnostic_config();
    c.controller.autostart = controlled;
    Loop board(kId);
    FakeHost host(board);
    host.heartbeat();
    host.send(hw_bridge::model_payload(c));
    host.send(hw_bridge::config_payload(c));
    EXPECT_EQ(host.last_ack().reason, static_cast<uint8_t>(link::AckReason::kOk));
    EXPECT_TRUE(board.configured());
    const auto reference = estimator::make_estimator(c);
    plant_sim::Simulation sim(plant_sim::simulation_params(c));
    double sum_sq = 0.0, diff_sq = 0.0, err_sq = 0.0;
    int n = 0;
    const int ticks = static_cast<int>(3.0 * c.loop.rate_hz);
    for (int k = 0; k < ticks; ++k) {
      if (k % 20 == 0) host.heartbeat();
      const plant_sim::Measured m = sim.measure();
      const link::SensorBlock s = hw_bridge::sensor_block(m);
      const float f = tick(board, host, s);
      const estimator::bench::Sample<double> in{s.x_r,  s.xd_r,  s.xdd_r, s.f_r,   s.x_h,
                                                s.xd_h, s.xdd_h, s.f_i,   s.valid, s.fresh};
      estimator::AnyOutput ref{};
      reference->step(in, 1, ref);
      if (k * 2 > ticks) {
        const double fi = sim.truth().out.f_i;
        sum_sq += fi * fi;
        diff_sq += std::pow(static_cast<double>(board.last_estimate_n()) - ref.f_i, 2);
        err_sq += std::pow(static_cast<double>(board.last_estimate_n()) - fi, 2);
        ++n;
      }
      sim.advance(static_cast<double>(f));
      host.drain();
      host.heard = Heard{};
    }
    EXPECT_EQ(board.mode(), controlled ? controller::Mode::kFull : controller::Mode::kDisabled);
    *rms_vs_host = std::sqrt(diff_sq / n);
    *rms_error = std::sqrt(err_sq / n);
    return std::sqrt(sum_sq / n);
  };
  double vs_host_passive = 0.0, vs_host = 0.0, error_passive = 0.0, error = 0.0;
  const double passive = run(false, &vs_host_passive, &error_passive);
  const double controlled = run(true, &vs_host, &error);
  std::printf(
      "agnostic on the board: RMS f_i passive %.3f N, controlled %.3f N (ratio %.4f); estimate error %.3f / "
      "%.3f N; board vs host estimator %.2g / %.2g N\n",
      passive, controlled, controlled / passive, error_passive, error, vs_host_passive, vs_host);
  EXPECT_GT(passive, 1.0);
  EXPECT_LT(controlled / passive, 0.05) << controlled << " N vs " << passive << " N";
  // float on the board, double on the host, the same filter: far below the estimate's own error.
  EXPECT_LT(vs_host_passive, 0.05 * error_passive + 1e-3);
  EXPECT_LT(vs_host, 0.05 * std::max(error, 0.05) + 1e-3);
}

}  // namespace
}  // namespace lucid::board
