// SPDX-License-Identifier: MIT
// lucid-lcm-flood: the rogue publisher of `scripts/bench faults` (issue 16): a second SENSOR
// stream of plausible samples (its own stream id, seq counting up from 0, stamped with the wall
// clock as it goes out) at --rate-hz for --duration-s. Paced on the monotonic clock without
// sleeping: when the OS holds it, it catches up in a burst, and it gives up after twice the
// planned time. A Python publisher reached 12-21 of the 50 kHz asked on the 2-vCPU VM.
// Prints one line: sent=N publish_errors=E seconds=S first_utime=U (U: the wall clock of the
// first packet, us).

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <lucid/sensor_sample_t.hpp>

#include "lucid/common/bus.hpp"
#include "lucid/common/process.hpp"

int main(int argc, char** argv) {
  return lucid::run_process("lucid-lcm-flood", [&] {
    CLI::App app{"lucid-lcm-flood: a rogue stream of plausible sensor samples, for the fault matrix."};
    std::string url = "udpm://239.255.76.67:7667?ttl=0";
    std::string channel = "SENSOR";
    double rate_hz = 50000.0;
    double duration_s = 0.2;
    int64_t stream_id = 0;
    app.add_option("--lcm-url", url, "LCM URL")->capture_default_str();
    app.add_option("--channel", channel, "channel to flood")->capture_default_str();
    app.add_option("--rate-hz", rate_hz, "messages per second, 1..1e6")
        ->check(CLI::Range(1.0, 1e6))
        ->capture_default_str();
    app.add_option("--duration-s", duration_s, "planned length of the flood, 0.001..60 s")
        ->check(CLI::Range(0.001, 60.0))
        ->capture_default_str();
    app.add_option("--stream-id", stream_id, "the rogue stream's id, 1..2^62 (not the bench's)")
        ->required()
        ->check(CLI::Range(int64_t{1}, int64_t{1} << 62));
    lucid::parse_command_line(app, argc, argv);

    lucid::LcmBus bus(url);
    lucid::sensor_sample_t s{};
    s.stream_id = stream_id;
    s.x_r = s.x_h = 0.01;
    s.valid = s.fresh = 0x7F;
    const auto count = static_cast<int64_t>(rate_hz * duration_s);
    const double period_us = 1e6 / rate_hz;
    const double give_up_us = 2.0 * static_cast<double>(count) * period_us;
    const int64_t t0_us = lucid::monotonic_us();
    const int64_t first_utime = lucid::wall_utime();
    int64_t sent = 0;
    while (sent < count) {
      const auto t_us = static_cast<double>(lucid::monotonic_us() - t0_us);
      if (t_us >= give_up_us) break;
      const int64_t due = std::min(count, static_cast<int64_t>(t_us / period_us) + 1);
      for (; sent < due; ++sent) {
        s.seq = sent;
        s.utime = s.sample_utime = sent == 0 ? first_utime : lucid::wall_utime();
        bus.publish(channel, s);
      }
    }
    const double seconds = static_cast<double>(lucid::monotonic_us() - t0_us) * 1e-6;
    std::printf("sent=%lld publish_errors=%lld seconds=%.6f first_utime=%lld\n", static_cast<long long>(sent),
                static_cast<long long>(bus.publish_errors()), seconds, static_cast<long long>(first_utime));
    return 0;
  });
}
