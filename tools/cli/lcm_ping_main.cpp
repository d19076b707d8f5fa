// SPDX-License-Identifier: MIT
// lucid-lcm-ping: the baselines for the loop benchmark. An echo thread with its own LCM
// instance answers pings of the size of a sensor_sample_t; the main thread measures the round
// trip (two hops) through the same multicast transport the process set uses, and the echo
// thread the one-way time of each ping (one hop; one process, so one clock).

#include <CLI/CLI.hpp>

#include <atomic>
#include <cstdio>
#include <lucid/sensor_sample_t.hpp>
#include <thread>

#include "lucid/common/bus.hpp"
#include "lucid/common/histogram.hpp"
#include "lucid/common/process.hpp"

int main(int argc, char** argv) {
  return lucid::run_process("lucid-lcm-ping", [&] {
    CLI::App app{"lucid-lcm-ping: LCM round-trip latency (sensor_sample_t-sized messages), the loop baseline."};
    std::string url = "udpm://239.255.76.67:7667?ttl=0";
    int64_t count = 20000;
    app.add_option("--lcm-url", url, "LCM URL")->capture_default_str();
    app.add_option("--count", count, "number of pings")->check(CLI::Range(int64_t{10}, int64_t{10000000}));
    lucid::parse_command_line(app, argc, argv);

    std::atomic<bool> stop{false};
    lucid::LcmBus echo_bus(url);
    lucid::MicrosHistogram one_way(100000);  // the echo thread's until it is joined
    echo_bus.subscribe<lucid::sensor_sample_t>("LUCID_PING", [&](const lucid::sensor_sample_t& m) {
      one_way.record(lucid::monotonic_us() - m.sample_utime);
      echo_bus.publish("LUCID_PONG", m);
    });
    std::thread echo([&] {
      while (!stop) echo_bus.handle_for(10000);
    });

    lucid::LcmBus bus(url);
    lucid::MicrosHistogram rtt(100000);
    int64_t received_seq = -1;
    int64_t lost = 0;
    bus.subscribe<lucid::sensor_sample_t>("LUCID_PONG", [&](const lucid::sensor_sample_t& m) {
      received_seq = m.seq;
      rtt.record(lucid::monotonic_us() - m.sample_utime);
    });
    lucid::sensor_sample_t ping{};
    for (int64_t i = 0; i < count; ++i) {
      ping.seq = i;
      ping.sample_utime = lucid::monotonic_us();
      bus.publish("LUCID_PING", ping);
      const int64_t deadline = lucid::monotonic_us() + 100000;
      while (received_seq < i && lucid::monotonic_us() < deadline) bus.handle_for(deadline - lucid::monotonic_us());
      if (received_seq < i) ++lost;
    }
    stop = true;
    echo.join();
    std::printf(
        "pings=%lld lost=%lld rtt_us_p50=%.0f rtt_us_p99=%.0f rtt_us_max=%lld one_way_us_p50=%.0f "
        "one_way_us_p99=%.0f\n",
        static_cast<long long>(count), static_cast<long long>(lost), rtt.quantile(0.5), rtt.quantile(0.99),
        static_cast<long long>(rtt.max()), one_way.quantile(0.5), one_way.quantile(0.99));
    return lost == 0 ? 0 : 1;
  });
}
