// SPDX-License-Identifier: MIT
#pragma once
// In-process closed loop: plant + estimator + control law, ticked exactly like the LCM
// processes in lockstep (sample k -> estimate k -> command k -> integrate [t_k, t_k+1]).
// Deterministic and fast: for tests, benchmarks and sweeps. No I/O.

#include <cstdint>
#include <functional>
#include <string>

#include "lucid/config/config.hpp"

namespace lucid::tools {

/// Force and estimate metrics cover t >= plant_sim.metrics_start_s (as lucid-plant-sim's do).
struct ClosedLoopMetrics {
  int64_t ticks = 0;
  double rms_f_i_n = 0.0;
  double max_abs_f_i_n = 0.0;
  double rms_f_h_n = 0.0;
  double estimate_rmse_n = 0.0;
  double estimate_max_abs_error_n = 0.0;
  double rms_f_r_step_n = 0.0;    ///< RMS of f_r[k] - f_r[k-1]: command roughness (vibration), N
  double rms_f_fb_force_n = 0.0;  ///< RMS of the force-feedback term, N
  int64_t saturated = 0;
  int64_t safe_stops = 0;     ///< safe stops begun (not ticks in one), as lucid-controller counts them
  int64_t running_ticks = 0;  ///< ticks in FF, FF_ACC or FULL (0: the supervisor never ran, e.g. unstable gains)
};

/// One tick's values, for tests that look at trajectories.
struct TickRecord {
  int64_t seq;
  double t_s;
  double f_i;      ///< true interaction force, N
  double f_i_est;  ///< estimate, N
  double f_h;      ///< human force, N
  double f_r;      ///< command, N
  double x_r, x_h;
  int mode;        ///< controller Mode (actuator_cmd_t.MODE_*)
  uint32_t flags;  ///< command flags
  /// What the sensors reported (offsets, noise, IMU rate and delays included): a recording.
  struct Sensed {
    double x_r, xd_r, xdd_r, f_r, x_h, xd_h, xdd_h, f_i;
  } sensed;
};

/// How the loop runs, beyond the configuration.
struct ClosedLoopOptions {
  /// The bench estimator takes its covariance from the board's schedule
  /// (estimator::EstimatorOptions): faster, within 1e-4 N of the computed filter. Off by
  /// default, so that the loop equals the LCM processes in lockstep exactly.
  bool reuse_covariance = false;
};

/// Runs config.plant_sim.duration_s with the controller in config.controller.mode; calls
/// `observer` (if set) once per tick.
[[nodiscard]] ClosedLoopMetrics run_closed_loop(const SystemConfig& config,
                                                const std::function<void(const TickRecord&)>& observer = {},
                                                const ClosedLoopOptions& options = {});

}  // namespace lucid::tools
