// SPDX-License-Identifier: MIT
// LcmBus's in-process delivery (lucid-node): an own message on a deliver_in_process() channel
// reaches this bus's subscribers exactly once, within the dispatch that published it, and still
// goes out on the network (another LcmBus hears it); another process's messages on the channel
// arrive as usual; an overfull ring falls back to the network copy and loses nothing; a backlog
// of echoes, two subscribers and a handler publishing on its own channel double nothing. Over
// UDP multicast on a port of each test's own.
#include "lucid/common/bus.hpp"

#include <gtest/gtest.h>

#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <map>
#include <string>
#include <vector>

namespace lucid {
namespace {

std::string url(int port) { return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0"; }

estimate_t estimate(int64_t seq, int64_t source) {
  estimate_t e{};
  e.seq = seq;
  e.source_id = source;
  e.f_i = 0.5 * static_cast<double>(seq);
  return e;
}

/// Handles traffic until `done()` or 2 s.
template <class Done>
void pump(LcmBus& bus, Done done) {
  const int64_t end = monotonic_us() + 2000000;
  while (!done() && monotonic_us() < end) bus.handle_for(10000);
}

TEST(LcmBus, AnOwnMessageOnAnInProcessChannelArrivesOnceWithinTheDispatchThatPublishedIt) {
  LcmBus bus(url(17650));
  LcmBus other(url(17650));  // another process's view of the network
  bus.deliver_in_process("E");
  std::map<int64_t, int> seen;
  bus.subscribe<estimate_t>("E", [&](const estimate_t& e) { ++seen[e.seq]; });
  // A sample's handler publishes the estimate, as the estimator does beside the controller.
  bus.subscribe<sensor_sample_t>("S", [&](const sensor_sample_t& s) { bus.publish("E", estimate(s.seq, 7)); });
  std::map<int64_t, int> heard_elsewhere;
  other.subscribe<estimate_t>("E", [&](const estimate_t& e) { ++heard_elsewhere[e.seq]; });
  for (int64_t k = 0; k < 20; ++k) {
    sensor_sample_t s{};
    s.seq = k;
    other.publish("S", s);
    pump(bus, [&] { return seen.count(k) != 0; });
  }
  // Network copies (the echoes) still arrive after the local delivery: let them come.
  pump(bus, [&] { return bus.own_echoes() >= 20; });
  pump(other, [&] { return heard_elsewhere.size() >= 20; });
  ASSERT_EQ(seen.size(), 20U);
  for (const auto& [seq, n] : seen) EXPECT_EQ(n, 1) << "seq " << seq << " delivered " << n << " times";
  EXPECT_EQ(bus.delivered_in_process(), 20);
  EXPECT_EQ(bus.own_echoes(), 20) << "every own message went out on the network and its copy was dropped";
  ASSERT_EQ(heard_elsewhere.size(), 20U);  // loggers, lcm-spy and other hosts still see them
  for (const auto& [seq, n] : heard_elsewhere) EXPECT_EQ(n, 1) << seq;
}

TEST(LcmBus, TheEstimateOfASampleIsDeliveredBeforeHandleForReturns) {
  LcmBus bus(url(17651));
  LcmBus other(url(17651));
  bus.deliver_in_process("E");
  int estimates = 0;
  bus.subscribe<estimate_t>("E", [&](const estimate_t&) { ++estimates; });
  bus.subscribe<sensor_sample_t>("S", [&](const sensor_sample_t& s) { bus.publish("E", estimate(s.seq, 7)); });
  sensor_sample_t s{};
  other.publish("S", s);
  int samples_handled = 0;
  const int64_t end = monotonic_us() + 2000000;
  while (samples_handled == 0 && monotonic_us() < end) {
    const int n = bus.handle_for(10000);
    if (n > 0) {
      samples_handled = n;
      EXPECT_EQ(estimates, 1) << "the estimate waited for another handle_for()";
    }
  }
  EXPECT_GE(samples_handled, 2) << "the sample and its in-process estimate";
}

TEST(LcmBus, AnotherPublishersMessagesOnTheChannelStillArrive) {
  LcmBus bus(url(17652));
  LcmBus other(url(17652));
  bus.deliver_in_process("E");
  std::map<int64_t, int> by_source;
  bus.subscribe<estimate_t>("E", [&](const estimate_t& e) { ++by_source[e.source_id]; });
  for (int64_t k = 0; k < 5; ++k) {
    bus.publish("E", estimate(k, 1));    // own
    other.publish("E", estimate(k, 2));  // a second estimator: the controller must see it
  }
  pump(bus, [&] { return by_source[1] >= 5 && by_source[2] >= 5 && bus.own_echoes() >= 5; });
  EXPECT_EQ(by_source[1], 5);
  EXPECT_EQ(by_source[2], 5);
  EXPECT_EQ(bus.delivered_in_process(), 5);
}

TEST(LcmBus, BeyondItsRingOwnMessagesTakeTheNetworkWayAndNoneIsLostOrDoubled) {
  LcmBus bus(url(17653));
  std::map<int64_t, int> seen;
  bus.subscribe<estimate_t>("E", [&](const estimate_t& e) { ++seen[e.seq]; });
  bus.deliver_in_process("E");  // after the subscription: it is found
  constexpr int64_t kMessages = LcmBus::kLocalSlots + 36;
  for (int64_t k = 0; k < kMessages; ++k) bus.publish("E", estimate(k, 1));  // outside any dispatch
  pump(bus,
       [&] { return seen.size() >= static_cast<std::size_t>(kMessages) && bus.own_echoes() >= LcmBus::kLocalSlots; });
  ASSERT_EQ(seen.size(), static_cast<std::size_t>(kMessages));
  for (const auto& [seq, n] : seen) EXPECT_EQ(n, 1) << seq;
  EXPECT_EQ(bus.delivered_in_process(), LcmBus::kLocalSlots);
  EXPECT_EQ(bus.own_echoes(), LcmBus::kLocalSlots);
}

TEST(LcmBus, ABacklogOfSamplesDoesNotLetAnEchoThroughTwice) {
  // 300 samples wait unread; each one's estimate is delivered in process at once, while its
  // network copy queues behind the rest of the backlog: far more than kLocalSlots copies are
  // outstanding at a time, and none may reach the subscriber a second time.
  LcmBus bus(url(17658));
  LcmBus other(url(17658));
  bus.deliver_in_process("E");
  std::map<int64_t, int> seen;
  bus.subscribe<estimate_t>("E", [&](const estimate_t& e) { ++seen[e.seq]; });
  bus.subscribe<sensor_sample_t>("S", [&](const sensor_sample_t& s) { bus.publish("E", estimate(s.seq, 7)); });
  constexpr int64_t kSamples = 300;
  for (int64_t k = 0; k < kSamples; ++k) {
    sensor_sample_t s{};
    s.seq = k;
    other.publish("S", s);
  }
  pump(bus, [&] { return bus.own_echoes() >= kSamples; });
  ASSERT_EQ(seen.size(), static_cast<std::size_t>(kSamples));
  for (const auto& [seq, n] : seen) EXPECT_EQ(n, 1) << "seq " << seq << " delivered " << n << " times";
  EXPECT_EQ(bus.own_echoes(), kSamples);
  EXPECT_EQ(bus.echoes_forgotten(), 0);
}

TEST(LcmBus, EverySubscriberOfAnInProcessChannelGetsEachOwnMessageOnce) {
  LcmBus bus(url(17659));
  bus.deliver_in_process("E");
  std::map<int64_t, int> first;
  std::map<int64_t, int> second;
  bus.subscribe<estimate_t>("E", [&](const estimate_t& e) { ++first[e.seq]; });
  bus.subscribe<estimate_t>("E", [&](const estimate_t& e) { ++second[e.seq]; });
  for (int64_t k = 0; k < 10; ++k) bus.publish("E", estimate(k, 1));
  pump(bus, [&] { return bus.own_echoes() >= 10; });
  ASSERT_EQ(first.size(), 10U);
  ASSERT_EQ(second.size(), 10U);
  for (int64_t k = 0; k < 10; ++k) {
    EXPECT_EQ(first[k], 1) << k;
    EXPECT_EQ(second[k], 1) << k;
  }
}

TEST(LcmBus, AHandlerMayPublishOnTheChannelItIsDeliveredFromInOrder) {
  // Each delivery publishes the next message on the same in-process channel, up to 200: more
  // than the ring holds in all, never more than one at a time.
  LcmBus bus(url(17661));
  bus.deliver_in_process("E");
  std::vector<int64_t> order;
  bus.subscribe<estimate_t>("E", [&](const estimate_t& e) {
    order.push_back(e.seq);
    if (e.seq < 199) bus.publish("E", estimate(e.seq + 1, 1));
  });
  bus.publish("E", estimate(0, 1));
  pump(bus, [&] { return bus.own_echoes() >= 200; });
  ASSERT_EQ(order.size(), 200U);
  for (std::size_t k = 0; k < order.size(); ++k) EXPECT_EQ(order[k], static_cast<int64_t>(k));
  EXPECT_EQ(bus.delivered_in_process(), 200);
}

TEST(LcmBus, AChannelNotDeliveredInProcessKeepsTheNetworkWay) {
  LcmBus bus(url(17654));
  int seen = 0;
  bus.subscribe<estimate_t>("E", [&](const estimate_t&) { ++seen; });
  bus.publish("E", estimate(1, 1));
  pump(bus, [&] { return seen >= 1; });
  EXPECT_EQ(seen, 1);
  EXPECT_EQ(bus.delivered_in_process(), 0);
  EXPECT_EQ(bus.own_echoes(), 0);
}

}  // namespace
}  // namespace lucid
