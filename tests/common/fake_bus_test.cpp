// SPDX-License-Identifier: MIT
// The in-memory bus behaves as the LCM one does for a node: typed round trip, its own
// messages delivered back, undecodable messages and throwing handlers counted (never
// propagated), bounded batches, and a clock that moves only when the bus waits idle.
#include "lucid/common/fake_bus.hpp"

#include <gtest/gtest.h>

#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <stdexcept>

namespace lucid {
namespace {

TEST(FakeBus, DeliversTypedMessagesToEverySubscriberOfTheChannelOnly) {
  FakeBus bus;
  std::vector<int64_t> a, b, other;
  bus.subscribe<sensor_sample_t>("S", [&](const sensor_sample_t& s) { a.push_back(s.seq); });
  bus.subscribe<sensor_sample_t>("S", [&](const sensor_sample_t& s) { b.push_back(s.seq); });
  bus.subscribe<sensor_sample_t>("T", [&](const sensor_sample_t& s) { other.push_back(s.seq); });
  sensor_sample_t s{};
  s.seq = 7;
  s.x_r = 0.25;
  bus.inject("S", s);
  s.seq = 8;
  bus.publish("S", s);  // what the node publishes itself comes back too, as on LCM
  EXPECT_EQ(bus.handle_for(0), 2);
  EXPECT_EQ(a, (std::vector<int64_t>{7, 8}));
  EXPECT_EQ(b, a);
  EXPECT_TRUE(other.empty());
  const auto published = bus.published<sensor_sample_t>("S");
  ASSERT_EQ(published.size(), 1U);  // the injected one is not "published by the node"
  EXPECT_EQ(published[0].seq, 8);
  EXPECT_EQ(published[0].x_r, 0.25);
}

TEST(FakeBus, CountsUndecodableMessagesAndThrowingHandlersWithoutPropagating) {
  FakeBus bus;
  int calls = 0;
  bus.subscribe<estimate_t>("E", [&](const estimate_t&) {
    ++calls;
    throw std::runtime_error("handler bug");
  });
  bus.inject_raw("E", {1, 2, 3});  // not an estimate_t (wrong fingerprint, truncated)
  estimate_t e{};
  bus.inject("E", e);
  sensor_sample_t wrong_type{};
  bus.inject("E", wrong_type);
  EXPECT_NO_THROW(bus.handle_for(0));
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(bus.decode_errors(), 2);
  EXPECT_EQ(bus.handler_errors(), 1);
}

TEST(FakeBus, HandlesAtMostOneBatchPerCallAndMovesTimeOnlyWhenIdle) {
  FakeBus bus(5000);
  int n = 0;
  bus.subscribe<sensor_sample_t>("S", [&](const sensor_sample_t&) { ++n; });
  for (int i = 0; i < Bus::kMaxBatch + 10; ++i) bus.inject("S", sensor_sample_t{});
  EXPECT_EQ(bus.handle_for(1000), Bus::kMaxBatch);
  EXPECT_EQ(bus.now_us(), 5000);  // traffic: no waiting
  EXPECT_EQ(bus.handle_for(1000), 10);
  EXPECT_EQ(bus.handle_for(1000), 0);
  EXPECT_EQ(bus.now_us(), 6000);  // idle: waited the whole timeout
  EXPECT_EQ(n, Bus::kMaxBatch + 10);
  EXPECT_EQ(FakeBus(0, 1000).wall_us(), 1000);  // the wall clock is the fake clock plus its offset
}

}  // namespace
}  // namespace lucid
