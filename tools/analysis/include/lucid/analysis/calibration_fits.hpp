// SPDX-License-Identifier: MIT
#pragma once
// The least-squares fits of `lucid calibrate`, testable without the executable: the robot's
// dynamics (f_r - f_i = m xdd_r + b xd_r + F_c tanh(xd_r / v_c) + f_0) and the strap
// (f_i = K u + c u' + f_0, u = x_r - x_h). Setup-time code (Eigen dynamic sizes, allocates).

#include <Eigen/Core>
#include <cstddef>
#include <vector>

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

/// How the variance of a T-second mean of a signal falls with T, from batch means: each series
/// (evenly sampled every dt_s[i]) cut into whole blocks of T seconds, the blocks' means taken
/// about `mean`, pooled over the series. Fitted by V(T) = white_n2_s / T + bounded_n2_s2 / T^2
/// (both >= 0; over the block lengths with at least min_blocks blocks, least squares weighted by
/// each variance's own scatter, about sqrt(2 / blocks) of the model):
/// the first term is what a force with a finite integral time scale gives, the second what a
/// force whose integral stays bounded gives (a wearer moving back and forth on a bench: the mean
/// over T then falls as 1/T). Beyond the longest block the data say nothing, so the white term
/// is raised, if need be, to half the fitted variance there (times that length): the evidence of
/// a longer mean then grows no faster than a white force's. `fitted` is false (and both 0) with
/// fewer than two block lengths. Blocks with a non-finite value are skipped.
struct BlockVariance {
  struct Row {
    double block_s = 0.0;
    std::size_t blocks = 0;
    double variance = 0.0;  ///< of the block means, about `mean`
  };
  std::vector<Row> rows;  ///< the block lengths used
  double white_n2_s = 0.0;
  double bounded_n2_s2 = 0.0;
  bool fitted = false;
  [[nodiscard]] double model(double block_s) const {
    return white_n2_s / block_s + bounded_n2_s2 / (block_s * block_s);
  }
};
[[nodiscard]] BlockVariance fit_block_variance(const std::vector<Eigen::VectorXd>& series,
                                               const std::vector<double>& dt_s, double mean,
                                               const std::vector<double>& block_s, std::size_t min_blocks);

}  // namespace lucid::analysis
