// SPDX-License-Identifier: MIT
#pragma once
// The interface board's parameters ([board]): what the host sends the board in CONFIG besides
// the model, gains and limits of the other sections. The table (hw_bridge/src/params.cpp) holds
// every key's default, range, unit and help (docs/parameters.md). Setup-time only.

#include <cstdint>
#include <string>

#include "lucid/common/params.hpp"

namespace lucid {

struct BoardParams {
  std::string loop{};              ///< "board": the board runs estimator and law; "host": lucid-controller does
  double heartbeat_timeout_s{};    ///< no HEARTBEAT for this long: the board faults and ramps to zero, s
  int64_t telemetry_decimation{};  ///< TELEMETRY every n-th tick (docs/link-budget.md)
  double status_rate_hz{};         ///< STATUS rate, Hz

  BoardParams();  ///< the defaults of board_table()
};
[[nodiscard]] const ParamTable<BoardParams>& board_table();

}  // namespace lucid
