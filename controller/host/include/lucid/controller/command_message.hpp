// SPDX-License-Identifier: MIT
#pragma once
// The supervisor's tick from LCM messages and its command as actuator_cmd_t: shared by
// lucid-controller and lucid replay, so a replayed controller decides exactly as the live one
// (host side, needs the generated LCM types).

#include <lucid/actuator_cmd_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>

#include <cmath>

#include "lucid/config/config.hpp"
#include "lucid/controller/supervisor.hpp"

namespace lucid::controller {

constexpr int32_t kHumanAndRobotSignals = lucid::sensor_sample_t::XDD_H | lucid::sensor_sample_t::XDD_R |
                                          lucid::sensor_sample_t::XD_H | lucid::sensor_sample_t::XD_R;

/// Inputs for sample `s` with estimate `e` (nullptr: none yet), `age_ticks` = s.seq - e->seq.
/// With `use_estimate_signals` the law runs on the estimated velocities and accelerations,
/// otherwise on the sensors' (the estimate gives f_i, fd_i only).
inline TickInput<double> tick_input(const lucid::sensor_sample_t& s, const lucid::estimate_t* e, int64_t age_ticks,
                                    int64_t max_estimate_age_ticks, bool use_estimate_signals, double sample_age_s,
                                    int64_t seq_gap) {
  TickInput<double> in{};
  in.estimate =
      estimate_health(e != nullptr ? static_cast<uint32_t>(e->status) : 0U, age_ticks, max_estimate_age_ticks);
  in.sensor_inputs = {s.xdd_h, s.xdd_r, s.xd_h, s.xd_r, 0.0, 0.0, 0.0, 0.0};
  in.sensor_signals_fitted = (s.valid & kHumanAndRobotSignals) == kHumanAndRobotSignals;
  if (e != nullptr) {
    in.estimate_inputs = use_estimate_signals
                             ? Inputs<double>{e->xdd_h, e->xdd_r, e->xd_h, e->xd_r, e->f_i, e->fd_i, 0.0, 0.0}
                             : Inputs<double>{s.xdd_h, s.xdd_r, s.xd_h, s.xd_r, e->f_i, e->fd_i, 0.0, 0.0};
  } else {
    in.estimate_inputs = in.sensor_inputs;  // no estimate ever: finite placeholders, health says stale
  }
  in.sample_age_s = sample_age_s;
  in.seq_gap = seq_gap;
  return in;
}

/// Physical bounds beyond which a finite sample or estimate is absurd (docs/SAFETY.md).
struct Plausibility {
  double max_estimate_n;             ///< |f_i|, N
  double max_estimate_step_n;        ///< |f_i| change per tick, N
  double max_estimate_rate_n_per_s;  ///< |fd_i|, N/s
  double max_speed_m_per_s;          ///< |velocity|, m/s
  double max_acceleration_m_per_s2;  ///< |acceleration|, m/s^2
};

[[nodiscard]] inline Plausibility plausibility(const ControllerParams& c) {
  return {c.max_estimate_n, c.max_estimate_step_n, c.max_estimate_rate_n_per_s, c.max_speed_m_per_s,
          c.max_acceleration_m_per_s2};
}

/// The velocities and accelerations of `s` are within the bounds, fitted or not (the law may
/// use them either way; a NaN is left to the supervisor's own finiteness check).
[[nodiscard]] inline bool plausible_sample(const lucid::sensor_sample_t& s, const Plausibility& p) {
  const auto ok = [](double v, double bound) { return !std::isfinite(v) || std::fabs(v) <= bound; };
  return ok(s.xd_r, p.max_speed_m_per_s) && ok(s.xd_h, p.max_speed_m_per_s) &&
         ok(s.xdd_r, p.max_acceleration_m_per_s2) && ok(s.xdd_h, p.max_acceleration_m_per_s2);
}

/// The estimate's own values are possible: finite f_i, fd_i and variance, within the bounds
/// (the rate against the previous estimate is the caller's check: it knows which one that is).
[[nodiscard]] inline bool plausible_estimate(const lucid::estimate_t& e, const Plausibility& p) {
  const auto within = [](double v, double bound) { return std::isnan(v) || std::fabs(v) <= bound; };
  return std::isfinite(e.f_i) && std::fabs(e.f_i) <= p.max_estimate_n && std::isfinite(e.fd_i) &&
         std::fabs(e.fd_i) <= p.max_estimate_rate_n_per_s && std::isfinite(e.var_f_i) && e.var_f_i >= 0.0 &&
         within(e.xd_r, p.max_speed_m_per_s) && within(e.xd_h, p.max_speed_m_per_s) &&
         within(e.xdd_r, p.max_acceleration_m_per_s2) && within(e.xdd_h, p.max_acceleration_m_per_s2);
}

/// What the sample itself says beyond its values: absurd values, and the drive's watchdog zero.
inline void add_sample_checks(const lucid::sensor_sample_t& s, const Plausibility& p, TickInput<double>& in) {
  in.sample_plausible = plausible_sample(s, p);
  in.drive_timeout = (s.drive & lucid::sensor_sample_t::DRIVE_TIMEOUT) != 0;
  in.stream_conflict = (s.drive & lucid::sensor_sample_t::DRIVE_CONFLICT) != 0;  // the caller may add its own
}

/// The command fields of `out` for sample `s` (utime is the caller's).
inline void fill_command(const TickOutput<double>& out, const lucid::sensor_sample_t& s, bool no_estimate,
                         lucid::actuator_cmd_t& cmd) {
  const Command<double>& c = out.command;
  cmd.sample_utime = s.sample_utime;
  cmd.seq = s.seq;
  cmd.stream_id = s.stream_id;
  cmd.f_r = c.f_r;
  cmd.f_ff = c.f_ff;
  cmd.f_fb_acc = c.f_fb_acc;
  cmd.f_fb_force = c.f_fb_force;
  cmd.f_unlimited = c.f_unlimited;
  cmd.mode = static_cast<int8_t>(out.mode);
  cmd.flags = static_cast<int32_t>(c.flags) | (no_estimate ? lucid::actuator_cmd_t::FLAG_NO_ESTIMATE : 0);
}

}  // namespace lucid::controller
