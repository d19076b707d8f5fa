// SPDX-License-Identifier: MIT
#pragma once
// The estimator's parameters: the model and its noise, and the calibration `lucid calibrate`
// writes for the attachment-agnostic model.
// Each section's table (its _table() in the .cpp) holds every key's default, range, unit and help
// (docs/parameters.md is generated from it). Setup-time only.

#include <cstdint>
#include <string>
#include <vector>

#include "lucid/common/params.hpp"

namespace lucid {

struct EstimatorParams {
  std::string model{};
  /// Measurements the filter may use (names of sensor_sample_t fields); a row is used only
  /// when the sample also marks it valid and fresh.
  std::vector<std::string> measurements{};
  double position_std_m{};                     ///< R: position measurement std, m
  double velocity_std_m_per_s{};               ///< R: velocity measurement std, m/s
  double acceleration_std_m_per_s2{};          ///< R: acceleration measurement std, m/s^2
  double force_std_n{};                        ///< R: load cell std, N
  double human_force_rate_std_n_per_s{};       ///< Q: random-walk intensity of f_h, N/sqrt(s)
  double acceleration_process_std_m_per_s2{};  ///< Q: unmodelled acceleration, m/s^2 per sqrt(s)
  double initial_force_std_n{};                ///< P0: std of the initial human force, N
  double stale_after_s{};                      ///< input older than this is flagged stale, s
  double nis_gate_probability{};               ///< reject updates with NIS beyond this tail probability (0 = off)
  double measurement_delay_s{};                ///< known delay of the measurements: compensated, s
  double position_delay_s{};                   ///< known extra delay of x_r, x_h: compensated per row, s
  double velocity_delay_s{};                   ///< ... of xd_r, xd_h, s
  double acceleration_delay_s{};               ///< ... of xdd_r, xdd_h, s
  double force_delay_s{};                      ///< ... of f_i, s
  // EKF models (bench_human_model, adaptive, nonlinear)
  std::string spring_model{};              ///< the "nonlinear" model's spring shape
  double stiffness_scale_rate_std{};       ///< Q: random walk of the stiffness scale s, 1/sqrt(s)
  double damping_rate_std_n_s_per_m{};     ///< Q: random walk of the damping c, N s/m/sqrt(s)
  double offset_rate_std_n{};              ///< Q: random walk of the force offset, N/sqrt(s)
  double initial_scale_std{};              ///< P0 of s
  double initial_damping_std_n_s_per_m{};  ///< P0 of c
  double initial_offset_std_n{};           ///< P0 of f_0
  bool human_model{};                      ///< also use the human-force model row in adaptive/nonlinear
  double human_model_offset_n{};           ///< f_h,model = offset + sum a sin(2 pi f t + phi)
  std::vector<double> human_model_amplitudes_n{};
  std::vector<double> human_model_frequencies_hz{};
  std::vector<double> human_model_phases_rad{};
  double human_model_std_n{};                     ///< R of the human-force model row, N
  double tare_velocity_tolerance_m_per_s{};       ///< agnostic tare: at rest below this speed, m/s
  double tare_acceleration_tolerance_m_per_s2{};  ///< ... and this acceleration, m/s^2
  double tare_max_correction_n{};                 ///< a larger tare correction is refused, N
  double tare_ramp_s{};                           ///< a new tare correction fades in over this, s
  // robot_force (thesis Appendix B: the robot alone, its actuator force estimated)
  double robot_force_jerk_std{};          ///< Q: m/s^3/sqrt(Hz)
  double robot_force_rate_std{};          ///< Q: N/s/sqrt(Hz)
  double robot_force_unmodelled_std_n{};  ///< std of the Newton pseudo-row (friction), N

  EstimatorParams();  ///< the defaults of estimator_table()
};
[[nodiscard]] const ParamTable<EstimatorParams>& estimator_table();

struct CalibrationParams {
  double effective_mass_kg{};                     ///< m of m xdd_r = f_r - f_i - b xd_r - F_c s_c - f_0, kg
  double viscous_n_s_per_m{};                     ///< b, N·s/m
  double coulomb_n{};                             ///< F_c, N
  double coulomb_velocity_m_per_s{};              ///< v_c of s_c = tanh(xd_r / v_c), m/s
  double force_offset_n{};                        ///< f_0: offset between the f_r and f_i sensors, N
  double position_std_m{};                        ///< R, m
  double velocity_std_m_per_s{};                  ///< R, m/s
  double acceleration_std_m_per_s2{};             ///< R: fit residual / m, m/s^2
  double acceleration_process_std_m_per_s2{};     ///< Q, (m/s^2)/sqrt(Hz)
  double force_jerk_std{};                        ///< Q of the f_i rate random walk, N/s^2/sqrt(Hz)
  double output_lead_s{};                         ///< the robot signals lag the force by this: predicted ahead, s
  bool strap_enabled{};                           ///< use the fitted strap as a pseudo-measurement
  double strap_stiffness_n_per_m{};               ///< fitted K, N/m
  double strap_damping_n_s_per_m{};               ///< fitted c, N·s/m
  double strap_offset_n{};                        ///< fitted offset (encoder and load-cell zero), N
  double strap_std_n{};                           ///< residual of the strap fit, N
  bool regression_enabled{};                      ///< use the fitted regression as a pseudo-measurement
  bool regression_replaces_dynamics{};            ///< ... instead of the acceleration row (it contains it)
  std::vector<double> regression_coefficients{};  ///< theta (agnostic_model.hpp terms)
  double regression_position_mean_m{};            ///< p = (x_r - mean) / scale
  double regression_position_scale_m{};
  double regression_position_min_m{};  ///< x_r is clamped to the training range
  double regression_position_max_m{};
  double regression_std_n{};         ///< residual of the regression fit, N
  double session_offset_std_n{};     ///< std of the force offset between sessions, N (added to var_f_i)
  double tare_offset_std_n{};        ///< ... after a tare, N
  double session_offset_dof{};       ///< sessions session_offset_std_n was measured over (0: a Gaussian prior)
  double tare_offset_dof{};          ///< sessions tare_offset_std_n was measured over (0: a Gaussian prior)
  double rest_force_n{};             ///< load cell at rest in the calibration files: the tare's reference, N
  double rest_s{};                   ///< seconds of rest behind rest_force_n (0: none)
  bool offset_tracking{};            ///< track the session offset against interaction_mean_n (agnostic_model.hpp)
  double interaction_mean_n{};       ///< mean of the load cell's f_i over the calibration, N
  double interaction_noise_n2_s{};   ///< var of a W-second mean of f_i = this / W + ..., N^2 s
  double interaction_noise_n2_s2{};  ///< ... + this / W^2, N^2 s^2
  double force_variance_scale{};     ///< var_f_i = this * the filter's own variance + the offset's
  double offset_forget_s{};          ///< the tracker forgets older seconds with this time constant, s
  double offset_max_n{};             ///< the tracked offset is clamped to +-this, N
  double fit_residual_rms_n{};       ///< report: RMS residual of the dynamics fit, N
  int64_t fit_samples{};             ///< report: samples used by the fit

  CalibrationParams();  ///< the defaults of calibration_table()
};
[[nodiscard]] const ParamTable<CalibrationParams>& calibration_table();

}  // namespace lucid
