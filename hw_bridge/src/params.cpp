// SPDX-License-Identifier: MIT
#include "lucid/hw_bridge/params.hpp"

namespace lucid {

const ParamTable<BoardParams>& board_table() {
  static const ParamTable<BoardParams> table(
      "board", "The interface board behind lucid-hw-bridge (sent to it in CONFIG)",
      {
          choice("loop", &BoardParams::loop, "board", {"board", "host"},
                 "board: the board runs estimator, supervisor and law at loop.rate_hz (hardware default); host: "
                 "the board streams its sensors and applies lucid-controller's commands, its watchdog and force "
                 "limit still in charge (research)"),
          number("heartbeat_timeout_s", &BoardParams::heartbeat_timeout_s, 0.02, {0.001, 1}, "s",
                 "no HEARTBEAT from the host for this long: the board faults and ramps the force to zero"),
          integer("telemetry_decimation", &BoardParams::telemetry_decimation, 1, 1, 1000,
                  "the board sends TELEMETRY every n-th tick (docs/link-budget.md: what each link carries)"),
          number("status_rate_hz", &BoardParams::status_rate_hz, 10.0, {0.1, 1000}, "Hz",
                 "rate of the board's STATUS frames (counters, identity)"),
      });
  return table;
}

BoardParams::BoardParams() { board_table().set_defaults(*this); }

}  // namespace lucid
