// SPDX-License-Identifier: MIT
#pragma once
// The least-squares fits of `lucid calibrate`, testable without the executable: the robot's
// dynamics (f_r - f_i = m xdd_r + b xd_r + F_c tanh(xd_r / v_c) + f_0) and the strap
// (f_i = K u + c u' + f_0, u = x_r - x_h). Setup-time code (Eigen dynamic sizes, allocates).

#include <Eigen/Core>
#include <cstddef>

namespace lucid::analysis {

/// y ~ a coef, by column-pivoting Householder QR (rank-revealing: a collinear column gets 0).
struct LinearFit {
  Eigen::VectorXd coef;
  double residual_rms = 0.0;  ///< RMS of y - a coef
  double r_squared = 0.0;     ///< 1 - SS_res / SS_tot (0 when y is constant)
  std::size_t samples = 0;
};
[[nodiscard]] LinearFit least_squares(const Eigen::MatrixXd& a, const Eigen::VectorXd& y);

struct RobotDynamicsFit {
  double mass_kg = 0.0;            ///< m
  double viscous_n_s_per_m = 0.0;  ///< b
  double coulomb_n = 0.0;          ///< F_c
  double offset_n = 0.0;           ///< f_0
  LinearFit fit;
};
/// The robot's dynamics from its acceleration, velocity, actuator force and the interaction
/// force (the load cell), one entry per row; v_c > 0 smooths the Coulomb term.
[[nodiscard]] RobotDynamicsFit fit_robot_dynamics(const Eigen::VectorXd& xdd_r, const Eigen::VectorXd& xd_r,
                                                  const Eigen::VectorXd& f_r, const Eigen::VectorXd& f_i,
                                                  double coulomb_velocity_m_per_s);

struct StrapFit {
  double stiffness_n_per_m = 0.0;  ///< K
  double damping_n_s_per_m = 0.0;  ///< c
  double offset_n = 0.0;           ///< f_0
  LinearFit fit;
};
/// The strap from its deflection u, its rate u' and the interaction force, one entry per row.
[[nodiscard]] StrapFit fit_strap(const Eigen::VectorXd& deflection_m, const Eigen::VectorXd& deflection_rate_m_per_s,
                                 const Eigen::VectorXd& f_i);

/// The integral time scale of x (evenly sampled every dt_s): its autocorrelation (about x's
/// mean) integrated by the trapezoid rule from lag 0 to the last lag before it first drops to
/// zero or below, at most max_lag_s. With it the variance of a mean over T >> T_int seconds is
/// 2 T_int var(x) / T. 0 for fewer than 2 values or a constant x.
[[nodiscard]] double integral_time_scale_s(const Eigen::VectorXd& x, double dt_s, double max_lag_s);

}  // namespace lucid::analysis
