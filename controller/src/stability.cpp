// SPDX-License-Identifier: MIT
#include "lucid/controller/stability.hpp"

#include "lucid/controller/continuous_stability.hpp"
#include "lucid/controller/setup.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "lucid/estimator/discretize.hpp"

namespace lucid::controller {

namespace {

constexpr double kStableBelow = 1.0 - 1e-12;
constexpr int kMaxDelayMarginTicks = 256;  // search limit: the loop grows by a state per tick

/// Effective gains with the switched-off terms zeroed.
Gains<double> active(const LoopModel& m) { return active_gains(m.gains, m.terms); }

/// Row vectors giving the law's output from (z, f_a): v = gz z + ga f_a.
struct LawRows {
  Eigen::RowVectorXd gz;
  double ga;
};

LawRows law_rows(const LoopModel& m, int nz) {
  const Gains<double> g = active(m);
  const double k = m.stiffness_n_per_m, c = m.damping_n_s_per_m, mr = m.robot_mass_kg, mh = m.human_mass_kg;
  // Each signal as [coefficient of e, of e', of f_a].
  using Row = Eigen::RowVector3d;
  const Row f_i(k, c, 0.0);
  const Row xdd_h = f_i / mh;
  const Row xdd_r = (Row(0.0, 0.0, 1.0) - f_i) / mr;
  const Row edd = xdd_r - xdd_h;
  const Row ed(0.0, 1.0, 0.0);
  const Row fd_i = k * ed + c * edd;
  const Row v = g.robot_mass_kg * xdd_h + g.kp_acc_kg * (xdd_h - xdd_r) - g.ki_acc_n_s_per_m * ed - g.kp_force * f_i -
                g.kd_force_s * fd_i;
  LawRows out{Eigen::RowVectorXd::Zero(nz), 0.0};
  out.gz(0) = v(0);
  out.gz(1) = v(1);
  if (nz == 4) {
    out.gz(2) = v(2);  // the actuator force is a state
  } else {
    out.ga = v(2);  // ideal actuator: the force applied just before the sample is u[k-1]
  }
  return out;
}

template <int N>
void zoh(const Eigen::Matrix<double, N - 1, N - 1>& a, const Eigen::Matrix<double, N - 1, 1>& b, double dt,
         Eigen::MatrixXd& ad, Eigen::VectorXd& bd) {
  Eigen::Matrix<double, N, N> aug = Eigen::Matrix<double, N, N>::Zero();
  aug.template topLeftCorner<N - 1, N - 1>() = a * dt;
  aug.template topRightCorner<N - 1, 1>() = b * dt;
  const Eigen::Matrix<double, N, N> e = estimator::expm<double, N>(aug);
  ad = e.template topLeftCorner<N - 1, N - 1>();
  bd = e.template topRightCorner<N - 1, 1>();
}

double spectral_radius(const Eigen::MatrixXd& a) {
  if (a.size() == 0) return 0.0;
  const Eigen::EigenSolver<Eigen::MatrixXd> es(a, false);
  if (es.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

double closed_radius(const DiscreteLoop& l, double alpha) { return spectral_radius(l.a + alpha * l.b * l.c); }

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

LoopModel loop_model(const SystemConfig& c) {
  LoopModel m;
  m.robot_mass_kg = c.robot.mass_kg;
  m.human_mass_kg = c.human.mass_kg;
  m.stiffness_n_per_m = c.coupling.stiffness_n_per_m;
  m.damping_n_s_per_m = c.coupling.damping_n_s_per_m;
  m.gains = {c.robot.mass_kg, c.controller.kp_acc_kg, c.controller.ki_acc_n_s_per_m, c.controller.kp_force,
             c.controller.kd_force_s};
  m.terms = terms_of(mode_from_name(c.controller.mode));
  m.dt_s = 1.0 / c.loop.rate_hz;
  m.delay_ticks = static_cast<int>(std::lround(c.sensors.delay_s * c.loop.rate_hz));
  m.actuator_bandwidth_hz = c.actuator.bandwidth_hz;
  m.actuator_damping_ratio = c.actuator.damping_ratio;
  return m;
}

ContinuousVerdict continuous_verdict(const LoopModel& m) {
  const Quadratic<double> q =
      closed_loop_polynomial(m.robot_mass_kg, m.human_mass_kg, m.stiffness_n_per_m, m.damping_n_s_per_m, active(m));
  ContinuousVerdict v;
  v.a2 = q.a2;
  v.a1 = q.a1;
  v.a0 = q.a0;
  const std::complex<double> disc = std::sqrt(std::complex<double>(v.a1 * v.a1 - 4.0 * v.a2 * v.a0));
  if (v.a2 != 0.0) {
    v.roots[0] = (-v.a1 + disc) / (2.0 * v.a2);
    v.roots[1] = (-v.a1 - disc) / (2.0 * v.a2);
  }
  if (v.a2 * v.a0 > 0.0) {
    v.natural_hz = std::sqrt(v.a0 / v.a2) / (2.0 * M_PI);
    v.damping_ratio = v.a1 / (2.0 * std::sqrt(v.a2 * v.a0));
  }
  v.stable = q.stable();
  if (!v.stable) {
    if (v.a2 <= 0) {
      v.reason = "a2 = m_r + K_pa + K_df c = " + fmt(v.a2) + " <= 0";
    } else if (v.a0 <= 0) {
      v.reason = "a0 = (1 + K_pf + (m_r - m_ff)/m_h) K = " + fmt(v.a0) + " <= 0";
    } else {
      v.reason = "a1 = K_ia + g c + K K_df = " + fmt(v.a1) + " <= 0";
    }
  }
  return v;
}

DiscreteLoop discrete_loop(const LoopModel& m) {
  const bool ideal = m.actuator_bandwidth_hz <= 0.0;
  const int nz = ideal ? 2 : 4;
  const int d = std::max(0, m.delay_ticks);
  const int n = nz + 1 + d;
  const double k = m.stiffness_n_per_m, c = m.damping_n_s_per_m, mr = m.robot_mass_kg, mh = m.human_mass_kg;
  const double inv = 1.0 / mr + 1.0 / mh;
  Eigen::MatrixXd ad;
  Eigen::VectorXd bd;
  if (ideal) {
    Eigen::Matrix2d a;
    a << 0.0, 1.0, -k * inv, -c * inv;
    const Eigen::Vector2d b(0.0, 1.0 / mr);
    zoh<3>(a, b, m.dt_s, ad, bd);
  } else {
    const double w = 2.0 * M_PI * m.actuator_bandwidth_hz;
    Eigen::Matrix4d a;
    a << 0.0, 1.0, 0.0, 0.0,                                    //
        -k * inv, -c * inv, 1.0 / mr, 0.0,                      //
        0.0, 0.0, 0.0, 1.0,                                     //
        0.0, 0.0, -w * w, -2.0 * m.actuator_damping_ratio * w;  //
    const Eigen::Vector4d b(0.0, 0.0, 0.0, w * w);
    zoh<5>(a, b, m.dt_s, ad, bd);
  }
  const LawRows law = law_rows(m, nz);
  DiscreteLoop l{Eigen::MatrixXd::Zero(n, n), Eigen::MatrixXd::Zero(n, 1), Eigen::MatrixXd::Zero(1, n)};
  const int u_prev = nz;
  l.a.topLeftCorner(nz, nz) = ad;
  l.b.topRows(nz) = bd;
  l.b(u_prev, 0) = 1.0;  // u_prev' = u
  if (d == 0) {
    l.c.leftCols(nz) = law.gz;
    l.c(0, u_prev) = law.ga;
  } else {
    l.a.block(u_prev + 1, 0, 1, nz) = law.gz;  // s_1' = v[k]
    l.a(u_prev + 1, u_prev) = law.ga;
    for (int i = 1; i < d; ++i) l.a(u_prev + 1 + i, u_prev + i) = 1.0;  // s_i' = s_{i-1}
    l.c(0, n - 1) = 1.0;                                                // u[k] = v[k - d]
  }
  return l;
}

bool discrete_stable(const LoopModel& m) { return closed_radius(discrete_loop(m), 1.0) < kStableBelow; }

DiscreteVerdict discrete_verdict(const LoopModel& m) {
  DiscreteVerdict v;
  const DiscreteLoop l = discrete_loop(m);
  v.spectral_radius = closed_radius(l, 1.0);
  v.stable = v.spectral_radius < kStableBelow;
  if (!v.stable) {
    v.reason = "spectral radius " + fmt(v.spectral_radius) + " >= 1 (dt " + fmt(m.dt_s) + " s, delay " +
               std::to_string(m.delay_ticks) + " ticks, actuator " +
               (m.actuator_bandwidth_hz > 0 ? fmt(m.actuator_bandwidth_hz) + " Hz" : std::string("ideal")) + ")";
    v.delay_margin_ticks = -1;
    return v;
  }
  // Gain margin: the loop-gain factor where it turns unstable (bracket, then bisect).
  double lo = 1.0, hi = std::numeric_limits<double>::infinity();
  for (double alpha = 1.25; alpha <= 1e3; alpha *= 1.25) {
    if (closed_radius(l, alpha) >= kStableBelow) {
      hi = alpha;
      break;
    }
    lo = alpha;
  }
  if (std::isfinite(hi)) {
    for (int i = 0; i < 40; ++i) {
      const double mid = 0.5 * (lo + hi);
      (closed_radius(l, mid) < kStableBelow ? lo : hi) = mid;
    }
  }
  v.gain_margin = hi;
  // Phase margin: at the unit-gain crossings of T(e^{jw dt}) = C (zI - A)^-1 B; the loop closes
  // as u = T u, so the critical point is T = +1 and the margin is |arg T| there.
  const int n = static_cast<int>(l.a.rows());
  const Eigen::MatrixXcd ac = l.a.cast<std::complex<double>>();
  const Eigen::VectorXcd bc = l.b.col(0).cast<std::complex<double>>();
  const Eigen::RowVectorXcd cc = l.c.row(0).cast<std::complex<double>>();
  const auto loop_at = [&](double w) {
    const std::complex<double> z = std::exp(std::complex<double>(0.0, w * m.dt_s));
    const Eigen::MatrixXcd zi = z * Eigen::MatrixXcd::Identity(n, n) - ac;
    return std::complex<double>((cc * zi.partialPivLu().solve(bc))(0));
  };
  v.phase_margin_deg = 180.0;
  const double w_lo = 2.0 * M_PI * 0.01, w_hi = M_PI / m.dt_s * 0.999;
  constexpr int kPoints = 3000;
  double w_prev = w_lo;
  double mag_prev = std::abs(loop_at(w_lo)) - 1.0;
  for (int i = 1; i <= kPoints; ++i) {
    const double w = w_lo * std::pow(w_hi / w_lo, static_cast<double>(i) / kPoints);
    const double mag = std::abs(loop_at(w)) - 1.0;
    if ((mag_prev < 0.0) != (mag < 0.0)) {
      double a = w_prev, b = w;  // bisect the crossing
      for (int j = 0; j < 50; ++j) {
        const double mid = 0.5 * (a + b);
        ((std::abs(loop_at(mid)) - 1.0 < 0.0) == (mag_prev < 0.0) ? a : b) = mid;
      }
      const double pm = std::fabs(std::arg(loop_at(0.5 * (a + b)))) * 180.0 / M_PI;
      if (pm < v.phase_margin_deg) {
        v.phase_margin_deg = pm;
        v.crossover_hz = 0.5 * (a + b) / (2.0 * M_PI);
      }
    }
    w_prev = w;
    mag_prev = mag;
  }
  // Delay margin: extra ticks until it turns unstable (bracket by doubling, then bisect).
  const auto stable_with = [&](int extra) {
    LoopModel more = m;
    more.delay_ticks = m.delay_ticks + extra;
    return closed_radius(discrete_loop(more), 1.0) < kStableBelow;
  };
  int good = 0, bad = -1;
  for (int extra = 1; extra <= kMaxDelayMarginTicks; extra *= 2) {
    if (!stable_with(extra)) {
      bad = extra;
      break;
    }
    good = extra;
  }
  if (bad < 0) {
    v.delay_margin_ticks = good;
  } else {
    while (bad - good > 1) {
      const int mid = (good + bad) / 2;
      (stable_with(mid) ? good : bad) = mid;
    }
    v.delay_margin_ticks = good;
  }
  return v;
}

TuneResult tune_critically_damped(double robot_mass_kg, double stiffness_n_per_m, const std::string& free_gain,
                                  double value) {
  TuneResult r;
  const double m = robot_mass_kg, k = stiffness_n_per_m;
  if (!(m > 0.0) || !(k > 0.0) || !std::isfinite(value)) {
    r.error = "robot mass and stiffness must be > 0 and the free value finite";
    return r;
  }
  // All four follow from the common double root s = -w: K_pf = m w^2 / K - 1, K_df = 2 m w / K,
  // m_r + K_pa = K / w^2, K_ia = 2 K / w.
  double w = 0.0;
  if (free_gain == "kp_force") {
    if (value <= -1.0) {
      r.error = "kp_force must be > -1 (K (1 + K_pf) is the stiffness of the loop)";
      return r;
    }
    w = std::sqrt(k * (1.0 + value) / m);
  } else if (free_gain == "kd_force_s") {
    if (value <= 0.0) {
      r.error = "kd_force_s must be > 0";
      return r;
    }
    w = k * value / (2.0 * m);
  } else if (free_gain == "kp_acc_kg") {
    if (m + value <= 0.0) {
      r.error = "kp_acc_kg must be > -m_r = " + fmt(-m);
      return r;
    }
    w = std::sqrt(k / (m + value));
  } else if (free_gain == "ki_acc_n_s_per_m") {
    if (value <= 0.0) {
      r.error = "ki_acc_n_s_per_m must be > 0";
      return r;
    }
    w = 2.0 * k / value;
  } else {
    r.error = "free gain '" + free_gain + "' is not one of kp_force, kd_force_s, kp_acc_kg, ki_acc_n_s_per_m";
    return r;
  }
  r.gains = {m, k / (w * w) - m, 2.0 * k / w, m * w * w / k - 1.0, 2.0 * m * w / k};
  r.root_rad_per_s = -w;
  return r;
}

}  // namespace lucid::controller
