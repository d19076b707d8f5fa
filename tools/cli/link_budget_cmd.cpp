// SPDX-License-Identifier: MIT
// `lucid link-budget`: the board link's bytes per second against the links an STM32F4 board
// offers, from the codec's own frame sizes (lucid/link/frames.hpp), and the TELEMETRY
// decimation that fits each. docs/link-budget.md is this output (docs.link_budget_current).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>
#include <string>

#include "commands.hpp"
#include "lucid/link/frames.hpp"

namespace lucid::tools {

namespace {

struct Link {
  const char* name;
  double bytes_per_s;  ///< what the link carries per direction
  const char* basis;
};

std::string budget(double tick_hz, double status_hz, double heartbeat_hz, double headroom) {
  namespace lk = link;
  const struct {
    const char* name;
    std::size_t payload;
    const char* rate;
  } frames[] = {
      {"TELEMETRY", lk::wire_size<lk::TelemetryPayload>(), "per tick / decimation"},
      {"STATUS", lk::wire_size<lk::StatusPayload>(), "status rate"},
      {"ACK", lk::wire_size<lk::AckPayload>(), "per REQUEST, CONFIG"},
      {"HEARTBEAT", lk::wire_size<lk::HeartbeatPayload>(), "heartbeat rate"},
      {"REQUEST", lk::wire_size<lk::RequestPayload>(), "on demand"},
      {"CONFIG", lk::wire_size<lk::ConfigPayload>(), "on connect"},
      {"MODEL", lk::wire_size<lk::ModelPayload>(), "on connect (agnostic estimator)"},
      {"HOST_COMMAND", lk::wire_size<lk::HostCommandPayload>(), "per tick (host loop)"},
      {"PIL_SENSOR", lk::wire_size<lk::PilSensorPayload>(), "per tick (PIL)"},
  };
  // 8N1: 10 bit times per byte. USB full speed bulk: at most 19 packets of 64 B per 1 ms frame.
  const Link links[] = {
      {"USART 2 Mbit/s", 2e6 / 10.0, "8N1: 10 bits per byte"},
      {"USART 5.25 Mbit/s", 5.25e6 / 10.0, "APB2 84 MHz / 16"},
      {"USART 10.5 Mbit/s", 10.5e6 / 10.0, "APB2 84 MHz / 8 (OVER8)"},
      {"USB FS CDC", 19.0 * 64.0 * 1000.0 / 2.0, "half of 19 x 64 B per ms"},
  };
  std::string out;
  char line[256];
  out += "# Board link budget\n\nFrom `lucid link-budget` (the codec's frame sizes; rerun after changing a payload).\n";
  std::snprintf(line, sizeof line,
                "A frame on the wire is 0x00, COBS(8-byte header, payload, 4-byte CRC-32C), 0x00. Loop %.0f Hz, "
                "STATUS %.0f Hz, HEARTBEAT %.0f Hz; a link may be loaded to %.0f %%.\n\n",
                tick_hz, status_hz, heartbeat_hz, 100.0 * headroom);
  out += line;
  out += "| frame | payload B | wire B | sent |\n|---|---|---|---|\n";
  for (const auto& f : frames) {
    std::snprintf(line, sizeof line, "| %s | %zu | %zu | %s |\n", f.name, f.payload, lk::wire_frame_size(f.payload),
                  f.rate);
    out += line;
  }
  const double telemetry = static_cast<double>(lk::wire_frame_size(lk::wire_size<lk::TelemetryPayload>()));
  const double status = static_cast<double>(lk::wire_frame_size(lk::wire_size<lk::StatusPayload>()));
  const double heartbeat = static_cast<double>(lk::wire_frame_size(lk::wire_size<lk::HeartbeatPayload>()));
  const double command = static_cast<double>(lk::wire_frame_size(lk::wire_size<lk::HostCommandPayload>()));
  out +=
      "\n| link | carries B/s | board -> host, every tick | TELEMETRY decimation that fits | host -> board, "
      "host loop |\n|---|---|---|---|---|\n";
  for (const auto& l : links) {
    const double every_tick = telemetry * tick_hz + status * status_hz;
    constexpr int kMaxDecimation = 1000;
    int decimation = 1;
    while (decimation <= kMaxDecimation &&
           telemetry * tick_hz / decimation + status * status_hz > headroom * l.bytes_per_s) {
      ++decimation;
    }
    char fits[64];
    if (decimation > kMaxDecimation) {
      std::snprintf(fits, sizeof fits, "none up to %d", kMaxDecimation);
    } else {
      std::snprintf(fits, sizeof fits, "%d (%.0f Hz)", decimation, tick_hz / decimation);
    }
    const double host_loop = command * tick_hz + heartbeat * heartbeat_hz;
    std::snprintf(line, sizeof line, "| %s (%s) | %.0f | %.0f %% | %s | %.0f %% |\n", l.name, l.basis, l.bytes_per_s,
                  100.0 * every_tick / l.bytes_per_s, fits, 100.0 * host_loop / l.bytes_per_s);
    out += line;
  }
  out +=
      "\nThe host loop needs TELEMETRY every tick (the host computes each command from it): only a link\n"
      "that carries both directions every tick runs it at the full rate.\n";
  return out;
}

}  // namespace

Subcommand add_link_budget_command(CLI::App& parent) {
  auto* app = parent.add_subcommand("link-budget", "the board link's bytes per second against USART and USB links");
  struct Args {
    double tick_hz = 5000.0, status_hz = 10.0, heartbeat_hz = 100.0, headroom = 0.8;
  };
  auto a = std::make_shared<Args>();
  app->add_option("--loop-hz", a->tick_hz, "the board's loop rate")->check(CLI::Range(1.0, 1e5))->capture_default_str();
  app->add_option("--status-hz", a->status_hz, "STATUS rate")->check(CLI::Range(0.0, 1e4))->capture_default_str();
  app->add_option("--heartbeat-hz", a->heartbeat_hz, "HEARTBEAT rate")
      ->check(CLI::Range(0.0, 1e4))
      ->capture_default_str();
  app->add_option("--headroom", a->headroom, "the share of a link's capacity a budget may use")
      ->check(CLI::Range(0.01, 1.0))
      ->capture_default_str();
  return {app, [a] {
            std::printf("%s", budget(a->tick_hz, a->status_hz, a->heartbeat_hz, a->headroom).c_str());
            return 0;
          }};
}

}  // namespace lucid::tools
