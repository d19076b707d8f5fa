// SPDX-License-Identifier: MIT
#pragma once
// A simulated sensor reading as sensor_sample_t, and the plant's truth as sim_truth_t (host side,
// needs the generated LCM types): one conversion for lucid-plant-sim, lucid-board-emu and every
// test that writes samples.

#include <cstdint>
#include <lucid/sensor_sample_t.hpp>
#include <lucid/sim_truth_t.hpp>

#include "lucid/plant_sim/sensor_model.hpp"
#include "lucid/plant_sim/simulation.hpp"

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

/// The truth fields of `tr` from `t` (time stamps, seq and commands_late are the caller's).
inline void fill_truth(const TickTruth& t, lucid::sim_truth_t& tr) {
  tr.x_r = t.state.x_r;
  tr.xd_r = t.state.xd_r;
  tr.xdd_r = t.out.xdd_r;
  tr.x_h = t.state.x_h;
  tr.xd_h = t.state.xd_h;
  tr.xdd_h = t.out.xdd_h;
  tr.f_i = t.out.f_i;
  tr.f_h = t.f_h;
  tr.f_r_applied = t.out.f_r;
  tr.f_r_commanded = t.f_cmd;
}

}  // namespace lucid::plant_sim
