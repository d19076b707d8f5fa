// SPDX-License-Identifier: MIT
#pragma once
// Host-side wiring: simulation parameters from lucid's SystemConfig.

#include "lucid/config/config.hpp"
#include "lucid/plant_sim/simulation.hpp"

namespace lucid::plant_sim {

[[nodiscard]] SimulationParams simulation_params(const SystemConfig& c);

}  // namespace lucid::plant_sim
