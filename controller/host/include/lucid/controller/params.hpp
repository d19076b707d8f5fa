// SPDX-License-Identifier: MIT
#pragma once
// The controller's parameters: the law's gains and the supervisor's limits.
// Each section's table (its _table() in the .cpp) holds every key's default, range, unit and help
// (docs/parameters.md is generated from it). Setup-time only.

#include <cstdint>
#include <string>
#include <vector>

#include "lucid/common/params.hpp"

namespace lucid {

struct ControllerParams {
  std::string mode{};                ///< "disabled" (passive), "ff", "ff_acc" or "full"
  double kp_acc_kg{};                ///< K_p,a, N/(m/s^2)
  double ki_acc_n_s_per_m{};         ///< K_i,a, N/(m/s)
  double kp_force{};                 ///< K_p,f, N/N
  double kd_force_s{};               ///< K_d,f, N/(N/s)
  double slew_rate_n_per_s{};        ///< |df_r/dt| limit, N/s (0 = none)
  std::string signal_source{};       ///< accelerations/velocities: "estimate" or "sensor"
  double status_rate_hz{};           ///< controller_status_t rate, Hz
  bool autostart{};                  ///< arm and run in `mode` once inputs are healthy (simulation)
  double mode_ramp_s{};              ///< bumpless fade of a term on a mode change, s
  double fault_ramp_s{};             ///< a fault ramps the command to zero within this, s
  double max_sample_age_s{};         ///< older samples fault, s (0 = off, lockstep)
  int64_t max_seq_gap{};             ///< more missing samples in a row fault
  int64_t max_estimate_age_ticks{};  ///< an estimate this many ticks behind the sample is still used
  double estimate_wait_s{};          ///< a sample waits this long for its estimate, s
  std::string on_estimate_loss{};    ///< "degrade" (FF+acc on sensors) or "stop"
  double recover_after_s{};      ///< degraded: healthy estimate this long -> force feedback back, s (0 = by request)
  double sample_timeout_s{};     ///< no sample this long while engaged -> FAULT, s
  double request_rate_hz{};      ///< sustained request rate; beyond it requests are dropped unread, Hz
  double request_burst{};        ///< requests allowed at once
  bool require_auth{};           ///< refuse requests not signed with the operators' key (docs/SAFETY.md)
  double request_max_age_s{};    ///< a request whose utime is further than this from the receiver's clock is stale, s
  double max_estimate_n{};       ///< plausibility: |f_i| of an estimate, N
  double max_estimate_step_n{};  ///< plausibility: |f_i| change per tick, N
  double max_estimate_rate_n_per_s{};  ///< plausibility: |fd_i| of an estimate, N/s
  double max_speed_m_per_s{};          ///< plausibility: |velocity| of a sample or estimate, m/s
  double max_acceleration_m_per_s2{};  ///< plausibility: |acceleration| of a sample or estimate, m/s^2

  ControllerParams();  ///< the defaults of controller_table()
};
[[nodiscard]] const ParamTable<ControllerParams>& controller_table();

}  // namespace lucid
