// SPDX-License-Identifier: MIT
#pragma once
// The CONFIG frame of a lucid configuration: what lucid-hw-bridge sends the board on connect.

#include "lucid/config/config.hpp"
#include "lucid/link/frames.hpp"

namespace lucid::hw_bridge {

/// The model, gains, limits and [board] keys of `c` as a CONFIG payload (floats).
[[nodiscard]] link::ConfigPayload config_payload(const SystemConfig& c);

}  // namespace lucid::hw_bridge
