// SPDX-License-Identifier: MIT
#include "lucid/estimator/params.hpp"

#include <cmath>
#include <limits>

namespace lucid {

namespace {
constexpr double kBig = 1e6;
constexpr std::size_t kMaxHumanModelSines = 4;  ///< the EKFs' human-force model holds at most this many
}  // namespace

const ParamTable<EstimatorParams>& estimator_table() {
  static const ParamTable<EstimatorParams> table(
      "estimator", "Estimator process: the model and its noise",
      {choice("model", &EstimatorParams::model, "bench_random_walk",
              {"bench_random_walk", "agnostic", "bench_human_model", "adaptive", "nonlinear", "robot_force"},
              "bench_random_walk: two-mass model; agnostic: f_i as a state on the calibrated robot dynamics; "
              "bench_human_model: two-mass EKF with the human-force model; adaptive: stiffness, damping and "
              "offset as states; nonlinear: estimator.spring_model's strap, adaptive; robot_force: the robot "
              "alone, its actuator force from x_r (and f_r) (thesis Appendix B; f_i is not estimated)"),
       names("measurements", &EstimatorParams::measurements,
             std::vector<std::string>{"x_r", "xd_r", "xdd_r", "x_h", "xd_h", "xdd_h"},
             {"x_r", "xd_r", "xdd_r", "x_h", "xd_h", "xdd_h", "f_i"},
             "measurements the filter may use (when also valid and fresh)"),
       number("position_std_m", &EstimatorParams::position_std_m, 1e-6, {0, 1, true}, "m",
              "R: position measurement std"),
       number("velocity_std_m_per_s", &EstimatorParams::velocity_std_m_per_s, 1e-3, {0, 100, true}, "m/s",
              "R: velocity measurement std"),
       number("acceleration_std_m_per_s2", &EstimatorParams::acceleration_std_m_per_s2, 0.05, {0, 1000, true}, "m/s^2",
              "R: acceleration measurement std"),
       number("force_std_n", &EstimatorParams::force_std_n, 0.5, {0, 1e4, true}, "N", "R: load cell std"),
       number("human_force_rate_std_n_per_s", &EstimatorParams::human_force_rate_std_n_per_s, 50.0, {0, kBig, true},
              "N/sqrt(s)", "Q: random-walk intensity of the human force state"),
       number("acceleration_process_std_m_per_s2", &EstimatorParams::acceleration_process_std_m_per_s2, 0.02, {0, kBig},
              "m/s^2/sqrt(s)", "Q: unmodelled acceleration of both masses"),
       number("initial_force_std_n", &EstimatorParams::initial_force_std_n, 50.0, {0, kBig, true}, "N",
              "P0: std of the initial human force"),
       number("stale_after_s", &EstimatorParams::stale_after_s, 0.002, {0, 10, true}, "s",
              "a sample older than this (sample_utime vs. the previous one) is flagged stale"),
       number("nis_gate_probability", &EstimatorParams::nis_gate_probability, 0.0, {0, 0.5}, "",
              "outlier gate: an update whose NIS has a tail probability below this is rejected (0 = off)"),
       number("measurement_delay_s", &EstimatorParams::measurement_delay_s, 0.0, {0, 0.1}, "s",
              "known delay of every measurement: the estimate is predicted ahead by it"),
       number("position_delay_s", &EstimatorParams::position_delay_s, 0.0, {0, 0.0128}, "s",
              "known extra delay of x_r, x_h: each such row is mapped back to the state of then (bench model)"),
       number("velocity_delay_s", &EstimatorParams::velocity_delay_s, 0.0, {0, 0.0128}, "s",
              "known extra delay of xd_r, xd_h (bench model)"),
       number("acceleration_delay_s", &EstimatorParams::acceleration_delay_s, 0.0, {0, 0.0128}, "s",
              "known extra delay of xdd_r, xdd_h (bench model)"),
       number("force_delay_s", &EstimatorParams::force_delay_s, 0.0, {0, 0.0128}, "s",
              "known extra delay of f_i (bench model)"),
       choice("spring_model", &EstimatorParams::spring_model, "linear", {"linear", "cubic", "quintic", "log"},
              "the strap shape the \"nonlinear\" model assumes (u0 = coupling.spring_reference_m)"),
       number("stiffness_scale_rate_std", &EstimatorParams::stiffness_scale_rate_std, 0.5, {0, 100}, "1/sqrt(s)",
              "Q: random walk of the stiffness scale (EKF models)"),
       number("damping_rate_std_n_s_per_m", &EstimatorParams::damping_rate_std_n_s_per_m, 10.0, {0, 1e6},
              "N*s/m/sqrt(s)", "Q: random walk of the strap damping (EKF models)"),
       number("offset_rate_std_n", &EstimatorParams::offset_rate_std_n, 5.0, {0, 1e6}, "N/sqrt(s)",
              "Q: random walk of the force offset (EKF models)"),
       number("initial_scale_std", &EstimatorParams::initial_scale_std, 0.5, {0, 100}, "", "P0 of the stiffness scale"),
       number("initial_damping_std_n_s_per_m", &EstimatorParams::initial_damping_std_n_s_per_m, 100.0, {0, 1e6},
              "N*s/m", "P0 of the strap damping"),
       number("initial_offset_std_n", &EstimatorParams::initial_offset_std_n, 10.0, {0, 1e6}, "N",
              "P0 of the force offset"),
       flag("human_model", &EstimatorParams::human_model, false,
            "adaptive/nonlinear: also use the human-force model row (always on in bench_human_model)"),
       number("human_model_offset_n", &EstimatorParams::human_model_offset_n, 0.0, {-1e4, 1e4}, "N",
              "human-force model: offset"),
       numbers("human_model_amplitudes_n", &EstimatorParams::human_model_amplitudes_n,
               std::vector<double>{30.0, 12.0, 5.0}, {-1e4, 1e4}, "N",
               "human-force model: sine amplitudes (at most 4)"),
       numbers("human_model_frequencies_hz", &EstimatorParams::human_model_frequencies_hz,
               std::vector<double>{0.5, 1.3, 2.9}, {0, 1000}, "Hz", "human-force model: sine frequencies"),
       numbers("human_model_phases_rad", &EstimatorParams::human_model_phases_rad,
               std::vector<double>{M_PI_2, -M_PI_2, M_PI_2}, {-100, 100}, "rad", "human-force model: sine phases"),
       number("robot_force_jerk_std", &EstimatorParams::robot_force_jerk_std, 10.0, {0, 1e9, true}, "m/s^3/sqrt(Hz)",
              "robot_force: Q of the jerk"),
       number("robot_force_rate_std", &EstimatorParams::robot_force_rate_std, 100.0, {0, 1e9, true}, "N/s/sqrt(Hz)",
              "robot_force: Q of the actuator-force random walk"),
       number("robot_force_unmodelled_std_n", &EstimatorParams::robot_force_unmodelled_std_n, 5.0, {0, 1e6, true}, "N",
              "robot_force: std of Newton's law as a pseudo-measurement (unmodelled friction)"),
       number("human_model_std_n", &EstimatorParams::human_model_std_n, 2.0, {0, 1e6, true}, "N",
              "R of the human-force model row (small: trust the model)"),
       number("tare_velocity_tolerance_m_per_s", &EstimatorParams::tare_velocity_tolerance_m_per_s, 0.005, {0, 1, true},
              "m/s", "agnostic tare: at rest means |xd_r| and |xd_h| below this"),
       number("tare_acceleration_tolerance_m_per_s2", &EstimatorParams::tare_acceleration_tolerance_m_per_s2, 0.5,
              {0, 100, true}, "m/s^2", "agnostic tare: ... and |xdd_r| and |xdd_h| below this"),
       number("tare_max_correction_n", &EstimatorParams::tare_max_correction_n, 30.0, {0, 1e4, true}, "N",
              "agnostic tare: a larger correction of the estimate is refused"),
       number("tare_ramp_s", &EstimatorParams::tare_ramp_s, 0.5, {0, 60, true}, "s",
              "agnostic tare: the correction fades in over this (no step in the force the controller sees)")},
      [](const EstimatorParams& e) {
        if (e.measurements.empty()) {
          throw ConfigError(
              "estimator.measurements = []: the estimator needs at least one measurement (allowed: a non-empty array "
              "of "
              "distinct names from: x_r, xd_r, xdd_r, x_h, xd_h, xdd_h, f_i)");
        }
        if (e.human_model_amplitudes_n.size() != e.human_model_frequencies_hz.size() ||
            e.human_model_amplitudes_n.size() != e.human_model_phases_rad.size() ||
            e.human_model_amplitudes_n.size() > kMaxHumanModelSines) {
          throw ConfigError(
              "estimator.human_model_amplitudes_n, _frequencies_hz and _phases_rad must have the same length, "
              "at most 4 (got " +
              std::to_string(e.human_model_amplitudes_n.size()) + ", " +
              std::to_string(e.human_model_frequencies_hz.size()) + ", " +
              std::to_string(e.human_model_phases_rad.size()) + ")");
        }
      });
  return table;
}

EstimatorParams::EstimatorParams() { estimator_table().set_defaults(*this); }

const ParamTable<CalibrationParams>& calibration_table() {
  static const ParamTable<CalibrationParams> table(
      "calibration", "Robot dynamics and noise fitted by `lucid calibrate` (attachment-agnostic model)",
      {number("effective_mass_kg", &CalibrationParams::effective_mass_kg, 16.0, {0, 1000, true}, "kg",
              "fitted effective robot mass"),
       number("viscous_n_s_per_m", &CalibrationParams::viscous_n_s_per_m, 0.0, {-1e5, 1e5}, "N*s/m",
              "fitted viscous friction"),
       number("coulomb_n", &CalibrationParams::coulomb_n, 0.0, {-1e4, 1e4}, "N", "fitted Coulomb friction"),
       number("coulomb_velocity_m_per_s", &CalibrationParams::coulomb_velocity_m_per_s, 0.01, {0, 10, true}, "m/s",
              "velocity scale of the smooth Coulomb term"),
       number("force_offset_n", &CalibrationParams::force_offset_n, 0.0, {-1e5, 1e5}, "N",
              "fitted f_r / f_i sensor offset"),
       number("position_std_m", &CalibrationParams::position_std_m, 1e-5, {0, 1, true}, "m", "R: position"),
       number("velocity_std_m_per_s", &CalibrationParams::velocity_std_m_per_s, 0.01, {0, 100, true}, "m/s",
              "R: velocity"),
       number("acceleration_std_m_per_s2", &CalibrationParams::acceleration_std_m_per_s2, 0.5, {0, 1e4, true}, "m/s^2",
              "R: acceleration (dynamics residual / mass)"),
       number("acceleration_process_std_m_per_s2", &CalibrationParams::acceleration_process_std_m_per_s2, 1.0, {0, 1e4},
              "m/s^2/sqrt(s)", "Q: unmodelled acceleration"),
       number("force_jerk_std", &CalibrationParams::force_jerk_std, 1e4, {0, 1e9, true}, "N/s^2/sqrt(Hz)",
              "Q: random walk of the interaction-force rate"),
       number("output_lead_s", &CalibrationParams::output_lead_s, 0.0, {0, 0.1}, "s",
              "fitted lag of the robot signals behind the force: the estimate is predicted ahead by it"),
       flag("strap_enabled", &CalibrationParams::strap_enabled, false,
            "use the fitted strap model as a pseudo-measurement"),
       flag("regression_enabled", &CalibrationParams::regression_enabled, false,
            "use the fitted regression of the measured signals as a pseudo-measurement of f_i"),
       flag("regression_replaces_dynamics", &CalibrationParams::regression_replaces_dynamics, true,
            "the regression replaces the acceleration row (it contains the robot dynamics)"),
       numbers("regression_coefficients", &CalibrationParams::regression_coefficients, std::vector<double>(11, 0.0),
               {-1e9, 1e9}, "",
               "regression coefficients, 11 (f_r, xdd_r, xd_r, tanh, 1, p, p^2, p^3, xd_h, xdd_h, x_r - x_h)"),
       number("regression_position_mean_m", &CalibrationParams::regression_position_mean_m, 0.0, {-1e3, 1e3}, "m",
              "position normalisation of the regression: mean"),
       number("regression_position_scale_m", &CalibrationParams::regression_position_scale_m, 1.0, {1e-9, 1e3, true},
              "m", "position normalisation of the regression: scale"),
       number("regression_position_min_m", &CalibrationParams::regression_position_min_m, -1e3, {-1e3, 1e3}, "m",
              "the regression clamps x_r to the training range: low end"),
       number("regression_position_max_m", &CalibrationParams::regression_position_max_m, 1e3, {-1e3, 1e3}, "m",
              "the regression clamps x_r to the training range: high end"),
       number("regression_std_n", &CalibrationParams::regression_std_n, 10.0, {0, 1e5, true}, "N",
              "residual of the regression fit"),
       number("strap_stiffness_n_per_m", &CalibrationParams::strap_stiffness_n_per_m, 10000.0, {-1e7, 1e7}, "N/m",
              "fitted strap K"),
       number("strap_damping_n_s_per_m", &CalibrationParams::strap_damping_n_s_per_m, 0.0, {-1e6, 1e6}, "N*s/m",
              "fitted strap c"),
       number("strap_offset_n", &CalibrationParams::strap_offset_n, 0.0, {-1e6, 1e6}, "N", "fitted strap offset"),
       number("strap_std_n", &CalibrationParams::strap_std_n, 10.0, {0, 1e5, true}, "N", "strap fit residual"),
       number("session_offset_std_n", &CalibrationParams::session_offset_std_n, 5.5, {0, 1e4}, "N",
              "std of the force offset between sessions (sensor drift, a re-donned strap), added to var_f_i; "
              "`lucid calibrate` measures it leaving one file out (default: the shared recordings' figure)"),
       number("tare_offset_std_n", &CalibrationParams::tare_offset_std_n, 3.5, {0, 1e4}, "N",
              "the same after a tare (lucid estimate --tare, lucid request tare)"),
       number("session_offset_dof", &CalibrationParams::session_offset_dof, 4.0, {0, 1e6}, "",
              "sessions session_offset_std_n was measured over: offset tracking's prior is a Student t of this "
              "dof (a std from few sessions is itself uncertain; 0: a Gaussian prior)"),
       number("tare_offset_dof", &CalibrationParams::tare_offset_dof, 4.0, {0, 1e6}, "",
              "sessions tare_offset_std_n was measured over (the prior after a tare; 0: a Gaussian prior)"),
       number("rest_force_n", &CalibrationParams::rest_force_n, 0.0, {-1e4, 1e4}, "N",
              "f_i the calibration's load cell read while robot and human were at rest (the tare's reference)"),
       number("rest_s", &CalibrationParams::rest_s, 0.0, {0, 1e6}, "s",
              "seconds of rest rest_force_n was measured over (0: none, a tare is refused)"),
       flag("offset_tracking", &CalibrationParams::offset_tracking, false,
            "track the force offset of this session: the estimate's long-run mean is pulled towards "
            "interaction_mean_n, with session_offset_std_n as the prior (`lucid calibrate` turns it on)"),
       number("interaction_mean_n", &CalibrationParams::interaction_mean_n, 0.0, {-1e4, 1e4}, "N",
              "mean of the load cell's f_i over the calibration files (offset tracking's reference)"),
       number("interaction_noise_n2_s", &CalibrationParams::interaction_noise_n2_s, 100.0, {1e-6, 1e9}, "N^2*s",
              "the variance of a W-second mean of f_i is interaction_noise_n2_s / W + interaction_noise_n2_s2 / W^2: "
              "what W seconds of estimate tell the offset tracker (`lucid calibrate` fits both to batch means)"),
       number("interaction_noise_n2_s2", &CalibrationParams::interaction_noise_n2_s2, 0.0, {0, 1e9}, "N^2*s^2",
              "the 1/W^2 term: a force whose integral stays bounded (a wearer moving back and forth)"),
       number("force_variance_scale", &CalibrationParams::force_variance_scale, 1.0, {1e-3, 1e3}, "",
              "var_f_i is the filter's own variance times this, plus the offset's (`lucid calibrate` measures how "
              "much the filter's variance understates its error on the calibration files)"),
       number("offset_forget_s", &CalibrationParams::offset_forget_s, 120.0, {1, 600}, "s",
              "the offset tracker forgets older seconds with this time constant (follows a drift; bounds how "
              "much of a long push it absorbs)"),
       number("offset_max_n", &CalibrationParams::offset_max_n, 30.0, {0, 1e3}, "N",
              "the tracked offset is clamped to +-this: a larger one is no sensor drift (a stuck or forged "
              "force reading must not be learnt away)"),
       number("fit_residual_rms_n", &CalibrationParams::fit_residual_rms_n, 0.0, {0, 1e6}, "N",
              "report: dynamics fit residual"),
       integer("fit_samples", &CalibrationParams::fit_samples, 0, 0, std::numeric_limits<int64_t>::max(),
               "report: samples used by the fit")});
  return table;
}

CalibrationParams::CalibrationParams() { calibration_table().set_defaults(*this); }

}  // namespace lucid
