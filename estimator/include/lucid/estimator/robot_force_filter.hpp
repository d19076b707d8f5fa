// SPDX-License-Identifier: MIT
#pragma once
// Robot-force filter of thesis Appendix B (issue "Estimator" 3b): the robot alone, no human
// attached, its actuator force estimated from the position (and, optionally, a force sensor).
// The thesis's test of the filter on hardware (§6.2.2): the estimated quantity is measured.
//
//   state x = [x_r, xd_r, xdd_r, f_r]; xdd_r' = w_j (jerk), f_r' = w_f (force random walk)
//   rows  z = [x_r, xd_r, xdd_r, f_r, 0 = m_r xdd_r - f_r]
// The thesis's B.3 writes xdd_r,k+1 = -f_r,k / m_r, an algebraic relation with a one-step delay
// and the wrong sign. Here Newton's law is a pseudo-measurement with the std of the
// unmodelled force (friction), and the model is discretised exactly (ZOH + Van Loan), so the
// position-only filter (thesis: "the second measurement is simply left out") and the
// position + force filter are one filter with different rows.

#include <cmath>
#include <cstdint>

#include "lucid/estimator/discretize.hpp"
#include "lucid/estimator/kalman_filter.hpp"

namespace lucid::estimator::robot_force {

enum State : int { kXr = 0, kXdR, kXddR, kFr, kStateSize };
enum Row : int { kRowXr = 0, kRowXdR, kRowXddR, kRowFr, kRowNewton, kRowCount };

template <typename Scalar>
using Model = LinearModel<Scalar, kStateSize, 1, kRowCount>;

template <typename Scalar>
struct Params {
  Scalar robot_mass_kg;
  Scalar position_std_m;
  Scalar velocity_std_m_per_s;
  Scalar acceleration_std_m_per_s2;
  Scalar force_std_n;
  Scalar unmodelled_force_std_n;  ///< std of the Newton pseudo-row (friction, cable drag)
  Scalar jerk_std;                ///< Q: m/s^3/sqrt(Hz)
  Scalar force_rate_std;          ///< Q: N/s/sqrt(Hz)
};

template <typename Scalar>
[[nodiscard]] Model<Scalar> discrete(const Params<Scalar>& p, Scalar dt_s) {
  Eigen::Matrix<Scalar, kStateSize, kStateSize> a = Eigen::Matrix<Scalar, kStateSize, kStateSize>::Zero();
  a(kXr, kXdR) = Scalar(1);
  a(kXdR, kXddR) = Scalar(1);
  const Eigen::Matrix<Scalar, kStateSize, 1> b = Eigen::Matrix<Scalar, kStateSize, 1>::Zero();
  Eigen::Matrix<Scalar, kStateSize, kStateSize> q = Eigen::Matrix<Scalar, kStateSize, kStateSize>::Zero();
  q(kXddR, kXddR) = p.jerk_std * p.jerk_std;
  q(kFr, kFr) = p.force_rate_std * p.force_rate_std;
  const auto sys = discretize<Scalar, kStateSize, 1>(a, b, q, dt_s);
  Model<Scalar> m;
  m.a = sys.a;
  m.b = sys.b;
  m.q = sys.q;
  m.c.setZero();
  m.d.setZero();
  m.c(kRowXr, kXr) = Scalar(1);
  m.c(kRowXdR, kXdR) = Scalar(1);
  m.c(kRowXddR, kXddR) = Scalar(1);
  m.c(kRowFr, kFr) = Scalar(1);
  m.c(kRowNewton, kXddR) = p.robot_mass_kg;
  m.c(kRowNewton, kFr) = Scalar(-1);
  m.r.setZero();
  m.r(kRowXr, kRowXr) = p.position_std_m * p.position_std_m;
  m.r(kRowXdR, kRowXdR) = p.velocity_std_m_per_s * p.velocity_std_m_per_s;
  m.r(kRowXddR, kRowXddR) = p.acceleration_std_m_per_s2 * p.acceleration_std_m_per_s2;
  m.r(kRowFr, kRowFr) = p.force_std_n * p.force_std_n;
  m.r(kRowNewton, kRowNewton) = p.unmodelled_force_std_n * p.unmodelled_force_std_n;
  m.rows = index_rows(m.r);
  return m;
}

/// Measurements of one sample; NaN = not measured (or not used).
template <typename Scalar>
struct Sample {
  Scalar x_r, xd_r, xdd_r, f_r;
};

template <typename Scalar>
struct Output {
  Scalar f_r, var_f_r, xd_r, xdd_r;
  Scalar nis;
  int nis_dof;
  bool rejected;
};

template <typename Scalar>
class Estimator {
 public:
  using Filter = KalmanFilter<Scalar, kStateSize, 1, kRowCount>;
  Estimator(const Model<Scalar>& m, Scalar initial_force_std_n) : m_(m), initial_force_std_n_(initial_force_std_n) {}

  [[nodiscard]] bool initialised() const { return initialised_; }
  [[nodiscard]] const Filter& filter() const { return filter_; }

  void step(const Sample<Scalar>& s, Output<Scalar>& out) {
    out.rejected = false;
    out.nis = Scalar(0);
    out.nis_dof = 0;
    typename Filter::Measurement z = Filter::Measurement::Zero();
    uint32_t mask = 1U << static_cast<unsigned>(kRowNewton);  // Newton's law always holds
    const auto use = [&](int row, Scalar v, Scalar limit) {
      if (std::isnan(v)) return;
      if (!std::isfinite(v) || std::fabs(v) > limit) {
        out.rejected = true;
        return;
      }
      z(row) = v;
      mask |= 1U << static_cast<unsigned>(row);
    };
    use(kRowXr, s.x_r, Scalar(100));
    use(kRowXdR, s.xd_r, Scalar(20));
    use(kRowXddR, s.xdd_r, Scalar(500));
    use(kRowFr, s.f_r, Scalar(20000));
    const typename Filter::Input u = Filter::Input::Zero();
    if (!initialised_) {
      if ((mask & (1U << kRowXr)) == 0U) {
        write(out);
        return;
      }
      typename Filter::State x0 = Filter::State::Zero();
      x0(kXr) = z(kRowXr);
      typename Filter::Covariance p0 = Filter::Covariance::Zero();
      p0(kXr, kXr) = m_.r(kRowXr, kRowXr);
      p0(kXdR, kXdR) = Scalar(0.01);
      p0(kXddR, kXddR) = Scalar(100);
      p0(kFr, kFr) = initial_force_std_n_ * initial_force_std_n_;
      filter_.reset(x0, p0);
      initialised_ = true;
    } else {
      filter_.predict(m_, u);
    }
    const auto r = filter_.update(m_, z, u, mask);
    out.nis = r.nis;
    out.nis_dof = r.dof;
    if (!filter_.healthy(Scalar(1e12))) initialised_ = false;
    write(out);
  }

 private:
  void write(Output<Scalar>& out) const {
    out.f_r = filter_.state()(kFr);
    out.var_f_r = filter_.covariance()(kFr, kFr);
    out.xd_r = filter_.state()(kXdR);
    out.xdd_r = filter_.state()(kXddR);
  }

  Model<Scalar> m_;
  Scalar initial_force_std_n_;
  Filter filter_;
  bool initialised_ = false;
};

}  // namespace lucid::estimator::robot_force
