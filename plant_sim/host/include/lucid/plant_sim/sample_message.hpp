// SPDX-License-Identifier: MIT
#pragma once
// A simulated sensor reading as sensor_sample_t (host side, needs the generated LCM types):
// one conversion for the plant simulator and every test that writes samples.

#include <cstdint>
#include <lucid/sensor_sample_t.hpp>

#include "lucid/plant_sim/sensor_model.hpp"

namespace lucid::plant_sim {

/// The measured fields, `valid` and `fresh` of `s` from `m` (time, seq and ids are the caller's).
inline void fill_sample(const Measured& m, lucid::sensor_sample_t& s) {
  s.x_r = m.x_r;
  s.xd_r = m.xd_r;
  s.xdd_r = m.xdd_r;
  s.f_r = m.f_r;
  s.x_h = m.x_h;
  s.xd_h = m.xd_h;
  s.xdd_h = m.xdd_h;
  s.f_i = m.f_i;
  s.valid = static_cast<int32_t>(m.valid);
  s.fresh = static_cast<int32_t>(m.fresh);
}

}  // namespace lucid::plant_sim
