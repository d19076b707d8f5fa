// SPDX-License-Identifier: MIT
// The firmware's timer-interrupt body (BoardRunner) and its byte rings, on the host: lockstep
// order, waiting without ticking, the silent host, the free clock, the bounded receive.
#include "lucid/board/board_runner.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "lucid/board/byte_ring.hpp"
#include "lucid/board/pil_io.hpp"
#include "lucid/config/config.hpp"
#include "lucid/hw_bridge/config_payload.hpp"

namespace lucid::board {
namespace {

namespace lk = link;

TEST(ByteRing, KeepsOrderRefusesWhenFullAndWrapsAround) {
  ByteRing<8> r;
  for (uint8_t i = 0; i < 8; ++i) EXPECT_TRUE(r.push(i));
  EXPECT_FALSE(r.push(99));
  EXPECT_EQ(r.dropped(), 1U);
  uint8_t b = 0;
  for (uint8_t i = 0; i < 5; ++i) {
    ASSERT_TRUE(r.pop(b));
    EXPECT_EQ(b, i);
  }
  const uint8_t more[] = {10, 11, 12, 13, 14, 15};
  EXPECT_EQ(r.push(more, sizeof more), 5U);  // 3 left + 5 = full
  const uint8_t* p = nullptr;
  std::vector<uint8_t> out;
  for (std::size_t n = r.peek(p); n > 0; n = r.peek(p)) {
    out.insert(out.end(), p, p + n);
    r.consume(n);
  }
  EXPECT_EQ(out, (std::vector<uint8_t>{5, 6, 7, 10, 11, 12, 13, 14}));
  EXPECT_TRUE(r.empty());
  // A bulk push across the ring's end (it starts at slot 5 of 8): the first three bytes before
  // the end, the rest from the start, read back in order.
  const uint8_t across[] = {20, 21, 22, 23, 24, 25};
  EXPECT_EQ(r.push(across, sizeof across), sizeof across);
  EXPECT_EQ(r.peek(p), 3U);
  out.clear();
  while (r.pop(b)) out.push_back(b);
  EXPECT_EQ(out, (std::vector<uint8_t>(across, across + sizeof across)));
  EXPECT_EQ(r.push(across, 0), 0U);
}

struct NoPlatform {
  int started = 0;
  void start_tx() { ++started; }
  uint32_t cycles() { return 0; }
  uint8_t cycle_source() { return 0; }
};

class Runner : public ::testing::Test {
 protected:
  using Io = PilIo<NoPlatform>;
  Runner() : loop_(Identity{1, 0x55U, 5000.0F, /*pil=*/true}) {}

  template <class P>
  void host_sends(const P& p) {
    uint8_t wire[lk::kMaxWireSize];
    const std::size_t n = lk::encode_frame(p, ++seq_, wire, sizeof wire);
    ASSERT_EQ(rx_.push(wire, n), n);
  }
  void heartbeat() { host_sends(lk::HeartbeatPayload{7, 1}); }
  void sample(uint32_t tick) {
    lk::PilSensorPayload s{};
    s.tick = tick;
    s.sensor.valid = s.sensor.fresh = 0xFF;
    host_sends(s);
  }
  /// The frames the board sent since the last call.
  std::vector<lk::TelemetryPayload> telemetry() {
    std::vector<lk::TelemetryPayload> out;
    uint8_t b = 0;
    while (tx_.pop(b)) {
      lk::TelemetryPayload t{};
      if (decoder_.push(b) == lk::DecodeStatus::kFrame && lk::decode_payload(decoder_, t)) out.push_back(t);
      lk::StatusPayload s{};
      if (decoder_.has_frame() && lk::decode_payload(decoder_, s)) ++statuses_;
    }
    return out;
  }
  BoardRunner<Io, 1024, 4096> runner(Clocking c) { return {loop_, io_, rx_, tx_, 200, 33600, c}; }

  BoardLoop<float> loop_;
  Io io_{};
  ByteRing<1024> rx_;
  ByteRing<4096> tx_;
  lk::FrameDecoder decoder_;
  uint32_t seq_ = 0;
  int statuses_ = 0;
};

TEST_F(Runner, LockstepTicksOncePerSampleAndWaitsWithoutOne) {
  auto r = runner(Clocking::kLockstep);
  EXPECT_FALSE(r.on_timer(200).ticked) << "no host yet: nothing to tick on";
  heartbeat();
  EXPECT_FALSE(r.on_timer(400).ticked);
  telemetry();
  EXPECT_EQ(statuses_, 1) << "the handshake STATUS goes out while waiting";
  sample(10);
  sample(11);
  heartbeat();
  sample(12);
  // All three in one period (the host leads: the board catches up), each its own tick.
  EXPECT_TRUE(r.on_timer(600).ticked);
  const auto t = telemetry();
  ASSERT_EQ(t.size(), 3U);
  EXPECT_EQ(t[0].pil_tick, 10U);
  EXPECT_EQ(t[1].pil_tick, 11U);
  EXPECT_EQ(t[2].pil_tick, 12U);
  EXPECT_EQ(t[2].sample_time_us, 12U * 200U) << "board time is the sample's";
  EXPECT_EQ(loop_.ticks(), 3);
  EXPECT_FALSE(r.on_timer(800).ticked) << "no new sample: wait";
  EXPECT_EQ(loop_.ticks(), 3);
}

TEST_F(Runner, ARepeatedOrOlderSampleIsDroppedNotTickedTwice) {
  auto r = runner(Clocking::kLockstep);
  heartbeat();
  sample(5);
  ASSERT_TRUE(r.on_timer(200).ticked);
  sample(5);  // a lockstep resend the board has already computed on
  sample(4);  // older still
  EXPECT_FALSE(r.on_timer(400).ticked);
  EXPECT_EQ(loop_.ticks(), 1);
  EXPECT_EQ(loop_.status(400).pil_superseded, 2U);
  sample(6);
  ASSERT_TRUE(r.on_timer(600).ticked);
  const auto t = telemetry();
  ASSERT_EQ(t.size(), 2U);
  EXPECT_EQ(t[1].pil_tick, 6U);
}

TEST_F(Runner, LockstepTicksFreeOnceAHostFallsSilent) {
  auto r = runner(Clocking::kLockstep);
  heartbeat();
  sample(0);
  uint32_t now = 200;
  ASSERT_TRUE(r.on_timer(now).ticked);
  telemetry();
  // Nothing for just under the default heartbeat timeout (100 ticks = 20 ms): still waiting.
  for (; now < 200 + 20000; now += 200) ASSERT_FALSE(r.on_timer(now + 200).ticked) << now;
  // Past it: the host is gone, the loop ticks on the held sample, marked not fresh.
  now += 400;
  ASSERT_TRUE(r.on_timer(now).ticked);
  const auto t = telemetry();
  ASSERT_EQ(t.size(), 1U);
  EXPECT_EQ(t[0].sensor.fresh, 0U);
  EXPECT_EQ(t[0].pil_tick, 0U);
  EXPECT_GE(t[0].sample_time_us, 20000U) << "board time advanced by the real wait";
  EXPECT_EQ(loop_.status(now).pil_host_silent, 1U);
}

TEST_F(Runner, FreeClockTicksEveryPeriodAndReceiveIsBounded) {
  auto r = runner(Clocking::kFree);
  std::vector<uint8_t> junk(1000, 0x5A);  // no delimiter: one overflow, then dropped bytes
  ASSERT_EQ(rx_.push(junk.data(), junk.size()), junk.size());
  EXPECT_TRUE(r.on_timer(200).ticked);
  constexpr std::size_t kBudget = BoardRunner<Io, 1024, 4096>::kMaxRxPerTick;
  EXPECT_EQ(rx_.size(), junk.size() - kBudget) << "at most kMaxRxPerTick per period";
  EXPECT_TRUE(r.on_timer(400).ticked);
  EXPECT_TRUE(rx_.empty());
  EXPECT_EQ(loop_.ticks(), 2) << "a tick every period, sample or not";
  EXPECT_GT(io_.platform.started, 0) << "the transmitter was started";
}

}  // namespace
}  // namespace lucid::board
