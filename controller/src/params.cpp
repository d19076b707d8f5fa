// SPDX-License-Identifier: MIT
#include "lucid/controller/params.hpp"

#include <cmath>
#include <limits>

namespace lucid {

namespace {
constexpr double kBig = 1e6;
constexpr int64_t kMaxEstimateAgeTicks = 50;
}  // namespace

const ParamTable<ControllerParams>& controller_table() {
  static const ParamTable<ControllerParams> table(
      "controller", "Controller process (thesis §2.2: FF + PI acceleration + PD force feedback) and its supervisor",
      {choice("mode", &ControllerParams::mode, "full", {"disabled", "ff", "ff_acc", "full"},
              "disabled: zero force (robot passive); ff; ff_acc; full"),
       number("kp_acc_kg", &ControllerParams::kp_acc_kg, 0.0, {-kBig, kBig}, "kg",
              "K_p,a (may be negative: critical damping with K_p,f > 0 needs m_r + K_p,a < m_r)"),
       number("ki_acc_n_s_per_m", &ControllerParams::ki_acc_n_s_per_m, 300.0, {0, kBig}, "N*s/m", "K_i,a"),
       number("kp_force", &ControllerParams::kp_force, 8.0, {0, kBig}, "", "K_p,f"),
       number("kd_force_s", &ControllerParams::kd_force_s, 0.01, {0, kBig}, "s", "K_d,f"),
       number("slew_rate_n_per_s", &ControllerParams::slew_rate_n_per_s, 0.0, {0, 1e9}, "N/s",
              "slew-rate limit of the command (0 = none)"),
       choice("signal_source", &ControllerParams::signal_source, "estimate", {"estimate", "sensor"},
              "where xd/xdd of both masses come from: the estimator's state or the raw sensors"),
       number("status_rate_hz", &ControllerParams::status_rate_hz, 10.0, {0, 1000, true}, "Hz",
              "rate of controller_status_t"),
       flag("autostart", &ControllerParams::autostart, false,
            "arm and run in controller.mode as soon as the inputs are healthy (simulation); false: wait for requests"),
       number("mode_ramp_s", &ControllerParams::mode_ramp_s, 0.05, {1e-4, 10}, "s",
              "bumpless: a control term fades in or out over this when the mode changes"),
       number("fault_ramp_s", &ControllerParams::fault_ramp_s, 0.02, {1e-4, 1}, "s",
              "on a fault the command ramps linearly to zero within this"),
       number("max_sample_age_s", &ControllerParams::max_sample_age_s, 0.001, {0, 10}, "s",
              "a sensor sample later than this on arrival is a fault (against the stream's best in the last second, on "
              "this host's monotonic clock: no clock sync needed; 0 = not checked: lockstep)"),
       integer("max_seq_gap", &ControllerParams::max_seq_gap, 5, 0, 1000000,
               "more sensor samples missing in a row than this is a fault"),
       integer("max_estimate_age_ticks", &ControllerParams::max_estimate_age_ticks, 2, 0, kMaxEstimateAgeTicks,
               "an estimate more ticks behind the sample than this is stale (the command then degrades or stops "
               "within this many ticks of the estimator's death)"),
       number("estimate_wait_s", &ControllerParams::estimate_wait_s, 0.001, {0, 60}, "s",
              "a sample waits this long for its estimate before the controller answers without it"),
       choice("on_estimate_loss", &ControllerParams::on_estimate_loss, "degrade", {"degrade", "stop"},
              "stale or diverged estimate: degrade (drop force feedback, FF+acc on the sensors) or stop (fault)"),
       number("recover_after_s", &ControllerParams::recover_after_s, 0.0, {0, 60}, "s",
              "degraded: after the estimate is healthy this long the force feedback fades back in (0 = only a "
              "run request leaves the degraded state)"),
       number("sample_timeout_s", &ControllerParams::sample_timeout_s, 0.1, {0.001, 10}, "s",
              "no sensor sample for this long while engaged is a fault (a dead or stalled sample source)"),
       number("request_rate_hz", &ControllerParams::request_rate_hz, 20.0, {0.1, 1000}, "Hz",
              "requests beyond this sustained rate are dropped unread (disarm has a budget of its own)"),
       number("request_burst", &ControllerParams::request_burst, 10.0, {1, 1000}, "",
              "requests allowed at once before the rate limit applies"),
       flag("require_auth", &ControllerParams::require_auth, true,
            "controller, estimator and bridge refuse requests without a valid MAC under the key of --key-file or "
            "$LUCID_KEY_FILE (false, without a key: anyone who can reach the network can arm the robot)"),
       number("request_max_age_s", &ControllerParams::request_max_age_s, 1.0, {0.01, 60}, "s",
              "a request whose utime is further than this from the receiver's clock is refused as stale (the "
              "operators' clocks must agree within it: NTP)"),
       number("max_estimate_n", &ControllerParams::max_estimate_n, 1000.0, {1, 1e6}, "N",
              "plausibility: an estimate with |f_i| above this is refused"),
       number("max_estimate_step_n", &ControllerParams::max_estimate_step_n, 10.0, {0.01, 1e6}, "N",
              "plausibility: an estimate whose f_i moves more than this per tick is refused"),
       number("max_estimate_rate_n_per_s", &ControllerParams::max_estimate_rate_n_per_s, 20000.0, {1, 1e9}, "N/s",
              "plausibility: an estimate with |fd_i| above this is refused"),
       number("max_speed_m_per_s", &ControllerParams::max_speed_m_per_s, 10.0, {0.01, 1e4}, "m/s",
              "plausibility: a sample or estimate with a velocity beyond this is refused (absurd input)"),
       number("max_acceleration_m_per_s2", &ControllerParams::max_acceleration_m_per_s2, 2000.0, {0.1, 1e6}, "m/s^2",
              "plausibility: a sample or estimate with an acceleration beyond this is refused (absurd input)")});
  return table;
}

ControllerParams::ControllerParams() { controller_table().set_defaults(*this); }

}  // namespace lucid
