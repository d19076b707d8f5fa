// SPDX-License-Identifier: MIT
// scripts/bench link, its measurements:
//   lucid-bench-link [Google Benchmark flags]   the codec on this host: TELEMETRY frames
//       encoded and decoded per second, next to a copy of the same bytes (the baseline);
//   lucid-bench-link round-trip N               over a pty: N raw echoes of a request-sized
//       write (the baseline: what the pty itself costs) and N requests to lucid-board-emu's
//       board loop, each timed to its ACK and to the TELEMETRY of the tick that took it.
//       Prints `key=value` lines (microseconds).
#include <benchmark/benchmark.h>
#include <pty.h>
#include <spdlog/spdlog.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "lucid/common/fake_bus.hpp"
#include "lucid/hw_bridge/config_payload.hpp"
#include "lucid/hw_bridge/emu/board_emu.hpp"
#include "lucid/hw_bridge/serial_port.hpp"
#include "lucid/link/frames.hpp"

namespace {

namespace link = lucid::link;

link::TelemetryPayload telemetry() {
  link::TelemetryPayload t{};
  t.stream_id = 0xC0FFEE;
  t.sensor.x_r = 0.01F;
  t.sensor.xdd_h = -1.5F;
  t.sensor.valid = t.sensor.fresh = 0x7F;
  t.f_i = 0.25F;
  t.f_cmd = 3.5F;
  return t;
}

void copy_frame_bytes(benchmark::State& state) {  // the baseline: moving the bytes only
  uint8_t wire[link::kMaxWireSize];
  const std::size_t n = link::encode_frame(telemetry(), 1, wire, sizeof wire);
  uint8_t out[link::kMaxWireSize];
  for (auto _ : state) {
    std::memcpy(out, wire, n);
    benchmark::DoNotOptimize(out);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(copy_frame_bytes);

void encode_telemetry(benchmark::State& state) {
  const link::TelemetryPayload t = telemetry();
  uint8_t wire[link::kMaxWireSize];
  uint32_t seq = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(link::encode_frame(t, ++seq, wire, sizeof wire));
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(encode_telemetry);

void decode_telemetry(benchmark::State& state) {
  uint8_t wire[link::kMaxWireSize];
  const std::size_t n = link::encode_frame(telemetry(), 1, wire, sizeof wire);
  link::FrameDecoder d;
  link::TelemetryPayload out{};
  for (auto _ : state) {
    for (std::size_t i = 0; i < n; ++i) {
      if (d.push(wire[i]) == link::DecodeStatus::kFrame) benchmark::DoNotOptimize(link::decode_payload(d, out));
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(decode_telemetry);

int64_t now_us() { return lucid::monotonic_us(); }

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

/// N echoes of a request-sized write through a raw pty (a thread echoes the master).
std::vector<double> raw_echo(int count) {
  int master = -1, slave = -1;
  if (::openpty(&master, &slave, nullptr, nullptr, nullptr) != 0) return {};
  termios tio{};
  ::tcgetattr(slave, &tio);
  ::cfmakeraw(&tio);
  ::tcsetattr(slave, TCSANOW, &tio);
  std::atomic<bool> stop{false};
  std::thread echo([&] {
    uint8_t b[512];
    while (!stop) {
      const ssize_t n = ::read(master, b, sizeof b);
      if (n > 0) (void)!::write(master, b, static_cast<std::size_t>(n));
    }
  });
  const std::size_t size = link::wire_frame_size(link::wire_size<link::RequestPayload>());
  std::vector<uint8_t> out(size, 0x55), in(size);
  std::vector<double> rtt;
  for (int i = 0; i < count; ++i) {
    const int64_t t0 = now_us();
    (void)!::write(slave, out.data(), size);
    std::size_t got = 0;
    while (got < size) {
      const ssize_t n = ::read(slave, in.data() + got, size - got);
      if (n > 0) got += static_cast<std::size_t>(n);
    }
    rtt.push_back(static_cast<double>(now_us() - t0));
  }
  stop = true;
  const uint8_t wake = 0;
  (void)!::write(slave, &wake, 1);
  echo.join();
  ::close(master);
  ::close(slave);
  return rtt;
}

/// A host on the emulator's pty: frames out, frames in.
struct Client {
  lucid::hw_bridge::SerialPort port;
  link::FrameDecoder decoder;
  uint32_t seq = 0;
  template <class P>
  uint32_t send(const P& p) {
    uint8_t wire[link::kMaxWireSize];
    const std::size_t n = link::encode_frame(p, ++seq, wire, sizeof wire);
    (void)port.write(wire, n);
    return seq;
  }
  /// Reads until `done(type)` is true for a frame, or 1 s. Returns the time it came.
  template <class Done>
  int64_t until(Done done) {
    uint8_t b[1024];
    const int64_t give_up = now_us() + 1000000;
    while (now_us() < give_up) {
      const auto r = port.read(b, sizeof b);
      for (std::size_t i = 0; i < r.bytes; ++i) {
        if (decoder.push(b[i]) == link::DecodeStatus::kFrame && done(decoder)) return now_us();
      }
    }
    return -1;
  }
};

int round_trip(int count) {
  spdlog::set_level(spdlog::level::warn);  // stdout carries the numbers only
  const std::vector<double> echo = raw_echo(count);
  const std::string dir = std::filesystem::temp_directory_path() / ("lucid-bench-link-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  lucid::SystemConfig c;
  c.plant_sim.duration_s = 0.0;  // until stopped
  lucid::hw_bridge::EmuOptions eo;
  eo.link_path = dir + "/board";
  lucid::FakeBus truth;
  std::atomic<bool> stop{false};
  lucid::hw_bridge::BoardEmu emu(c, truth, lucid::Channels{"BENCH_"}, eo);
  std::thread board([&] { emu.run([&] { return stop.load(); }); });
  Client host;
  std::string error;
  if (!host.port.open(eo.link_path, 2000000, error)) {
    std::fprintf(stderr, "lucid-bench-link: %s\n", error.c_str());
    stop = true;
    board.join();
    return 1;
  }
  link::HeartbeatPayload hb{};
  hb.session = 0xBE7C4;
  const auto is = [](const link::FrameDecoder& d, link::FrameType t) {
    return d.header().type == static_cast<uint8_t>(t);
  };
  host.send(hb);
  host.send(lucid::hw_bridge::config_payload(c));
  (void)host.until([&](const link::FrameDecoder& d) { return is(d, link::FrameType::kAck); });
  std::vector<double> to_ack, to_telemetry;
  for (int i = 0; i < count; ++i) {
    hb.host_time_us = static_cast<uint64_t>(now_us());
    host.send(hb);
    link::RequestPayload r{};
    r.session = hb.session;
    r.client_session = 1;
    r.action = static_cast<uint8_t>(link::RequestAction::kSetForceTarget);
    const int64_t t0 = now_us();
    const uint32_t seq = host.send(r);
    const int64_t t_ack = host.until([&](const link::FrameDecoder& d) {
      link::AckPayload a{};
      return link::decode_payload(d, a) && a.acked_seq == seq;
    });
    const int64_t t_tel = host.until([&](const link::FrameDecoder& d) { return is(d, link::FrameType::kTelemetry); });
    if (t_ack < 0 || t_tel < 0) continue;
    to_ack.push_back(static_cast<double>(t_ack - t0));
    to_telemetry.push_back(static_cast<double>(t_tel - t0));
  }
  stop = true;
  board.join();
  std::filesystem::remove_all(dir);
  std::printf("samples=%d answered=%zu\n", count, to_ack.size());
  std::printf("echo_us_p50=%.1f echo_us_p99=%.1f\n", percentile(echo, 0.5), percentile(echo, 0.99));
  std::printf("ack_us_p50=%.1f ack_us_p99=%.1f\n", percentile(to_ack, 0.5), percentile(to_ack, 0.99));
  std::printf("telemetry_us_p50=%.1f telemetry_us_p99=%.1f\n", percentile(to_telemetry, 0.5),
              percentile(to_telemetry, 0.99));
  return to_ack.size() == static_cast<std::size_t>(count) ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "round-trip") return round_trip(argc >= 3 ? std::atoi(argv[2]) : 2000);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
