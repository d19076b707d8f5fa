// SPDX-License-Identifier: MIT
#pragma once
// sensor_sample_t -> the cores' sample, AnyOutput -> estimate_t: shared by lucid-estimator and lucid replay (host side,
// needs the generated LCM types).

#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>

#include "lucid/estimator/any_estimator.hpp"

namespace lucid::estimator {

/// sensor_sample_t -> the cores' sample.
inline bench::Sample<double> core_sample(const lucid::sensor_sample_t& s) {
  return {s.x_r,
          s.xd_r,
          s.xdd_r,
          s.f_r,
          s.x_h,
          s.xd_h,
          s.xdd_h,
          s.f_i,
          static_cast<uint32_t>(s.valid),
          static_cast<uint32_t>(s.fresh)};
}

/// The cores' output -> estimate_t fields (not the header fields).
inline void fill_estimate(const AnyOutput& o, lucid::estimate_t& e) {
  e.f_i = o.f_i;
  e.fd_i = o.fd_i;
  e.f_h = o.f_h;
  e.var_f_i = o.var_f_i;
  e.xd_r = o.xd_r;
  e.xdd_r = o.xdd_r;
  e.xd_h = o.xd_h;
  e.xdd_h = o.xdd_h;
  e.model = o.model;
  e.state_len = static_cast<int8_t>(o.state_len);
  for (int i = 0; i < 12; ++i) {
    e.state[i] = o.state[i];
    e.var_state[i] = o.var_state[i];
  }
  e.nis = o.nis;
  e.nis_dof = static_cast<int8_t>(o.nis_dof);
  e.status = static_cast<int32_t>(o.status);
}

}  // namespace lucid::estimator
