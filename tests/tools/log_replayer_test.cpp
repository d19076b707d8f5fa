// SPDX-License-Identifier: MIT
// LogReplayer follows a recorded sample stream as the live estimator and controller do: a
// resync (the stream silent, then elsewhere) faults the engaged controller, a takeover by a
// new stream starts the supervisor afresh, and the replay's own output stays inert on a live
// set (source_id 0: the controller and the drive's gate refuse it).
#include "lucid/tools/replay.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <map>
#include <vector>

#include "lucid/plant_sim/sample_message.hpp"
#include "lucid/plant_sim/sim_setup.hpp"

namespace lucid::tools {
namespace {

constexpr int64_t kStreamA = 11;
constexpr int64_t kStreamB = 22;

struct Replayed {
  std::map<std::pair<int64_t, int64_t>, actuator_cmd_t> commands;  ///< by (stream, seq)
  std::vector<estimate_t> estimates;
};

TEST(LogReplayer, AResyncFaultsATakeoverRestartsAndTheOutputIsInert) {
  SystemConfig c;
  c.controller.mode = "full";
  ReplayOptions o;
  o.controller = true;
  o.copy_input = false;
  LogReplayer replayer(c, o);
  Replayed out;
  const EventSink sink = [&](int64_t, const std::string& channel, const uint8_t* data, std::size_t size) {
    if (channel == "REPLAY_COMMAND") {
      actuator_cmd_t m{};
      ASSERT_EQ(m.decode(data, 0, static_cast<int>(size)), static_cast<int>(size));
      out.commands[{m.stream_id, m.seq}] = m;
    } else if (channel == "REPLAY_ESTIMATE") {
      estimate_t e{};
      ASSERT_EQ(e.decode(data, 0, static_cast<int>(size)), static_cast<int>(size));
      out.estimates.push_back(e);
    }
  };
  plant_sim::Simulation sim(plant_sim::simulation_params(c));
  int64_t number = 0;
  const auto feed = [&](int64_t stream, int64_t seq, int64_t ts_us) {
    sensor_sample_t s{};
    plant_sim::fill_sample(sim.measure(), s);
    sim.advance(0.0);
    s.stream_id = stream;
    s.seq = seq;
    s.sample_utime = s.utime = ts_us;
    std::vector<uint8_t> bytes(static_cast<std::size_t>(s.getEncodedSize()));
    ASSERT_EQ(s.encode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()));
    LogEvent ev;
    ev.number = number++;
    ev.timestamp_us = ts_us;
    ev.channel = "SENSOR";
    ev.bytes = bytes.data();
    ev.size = bytes.size();
    replayer.process(ev, sink);
  };
  int64_t t = 1000000;
  for (int64_t k = 0; k < 3000; ++k, t += 200) feed(kStreamA, k, t);
  ASSERT_EQ(out.commands.at({kStreamA, 2999}).mode, actuator_cmd_t::MODE_FULL);
  EXPECT_GT(std::fabs(out.commands.at({kStreamA, 2999}).f_r), 0.0);
  const int64_t silence_us = static_cast<int64_t>(c.loop.stream_timeout_s * 1e6) + 1000;
  t += silence_us;  // the same stream, silent, then elsewhere: a resync, a gap beyond any limit
  for (int64_t k = 20000; k < 20010; ++k, t += 200) feed(kStreamA, k, t);
  EXPECT_EQ(out.commands.at({kStreamA, 20000}).mode, actuator_cmd_t::MODE_FAULT);
  EXPECT_EQ(out.commands.at({kStreamA, 20009}).mode, actuator_cmd_t::MODE_FAULT);  // latched
  t += silence_us;  // a new stream after the silence: a new experiment, the supervisor afresh
  for (int64_t k = 0; k < 10; ++k, t += 200) feed(kStreamB, k, t);
  EXPECT_NE(out.commands.at({kStreamB, 0}).mode, actuator_cmd_t::MODE_FAULT);
  EXPECT_EQ(replayer.stats().stream_restarts, 2);
  EXPECT_EQ(replayer.stats().samples, 3020);
  // Inert: nothing the replay writes names a publisher a live consumer would accept.
  for (const auto& e : out.estimates) ASSERT_EQ(e.source_id, 0);
  for (const auto& [key, cmd] : out.commands) ASSERT_EQ(cmd.source_id, 0);
}

}  // namespace
}  // namespace lucid::tools
