// SPDX-License-Identifier: MIT
#pragma once
// The plant tests' reference case: the default bench without damping or friction, and with no
// force limit, so its energy and modes have closed forms.
#include "lucid/plant_sim/two_mass_plant.hpp"

namespace lucid::plant_sim::testing {

inline PlantParams undamped() {
  PlantParams p;
  p.damping_n_s_per_m = 0.0;
  p.robot_friction_n_s_per_m = 0.0;
  p.force_limit_n = 1e9;
  return p;
}

}  // namespace lucid::plant_sim::testing
