// SPDX-License-Identifier: MIT
#pragma once
// The board's Io seam for processor in the loop (board_runner.hpp): the sensors arrive as
// PIL_SENSOR frames from the host (lucid-hw-bridge --pil forwards lucid-plant-sim's samples),
// the actuator value goes out in each tick's TELEMETRY (f_cmd, pil_tick), and there is no
// actuator of its own. `Transmit` starts the link's transmission (the firmware: the USART's TX
// interrupt; the host replay: nothing) and counts cycles. Portable: no heap, no exceptions.

#include "lucid/board/board_loop.hpp"

namespace lucid::board {

/// `Platform`: void start_tx(), uint32_t cycles(), uint8_t cycle_source().
template <class Platform>
struct PilIo {
  Platform platform;
  float last_f_n = 0.0F;  ///< the force the loop last asked for (TELEMETRY carries it)

  void init(bool /*emulated*/) {}
  /// Zero force at once (a fault): there is no actuator here but the value TELEMETRY reports.
  void safe() { last_f_n = 0.0F; }
  void safe_early() { safe(); }
  bool read(BoardLoop<float>& loop, link::PilSensorPayload& out) { return loop.take_pil_sample(out); }
  void actuate(float f_n) { last_f_n = f_n; }
  void transmit() { platform.start_tx(); }
  uint32_t cycles() { return platform.cycles(); }
  uint8_t cycle_source() { return platform.cycle_source(); }
};

}  // namespace lucid::board
