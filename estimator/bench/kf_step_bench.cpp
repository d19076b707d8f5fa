// SPDX-License-Identifier: MIT
// scripts/bench kf-step, its measurements:
//   lucid-bench-kf-step [Google Benchmark flags]   ns per estimator step for every model (double,
//       and float for the two the board runs), and the baseline measured in the same run: the
//       bench filter written with dynamic-size Eigen (MatrixXd), as a researcher would write it
//       without lucid's fixed-size core. Each benchmark reports heap allocations per step
//       (malloc is interposed in this binary) and, for the baseline, how far its estimate is from
//       lucid's bench filter on the same samples (the same filter: it must be ~0).
//   lucid-bench-kf-step export FILE                 the bench model, the samples and lucid's
//       estimates as JSON, for the FilterPy run of scripts/bench kf-step.
// All on the same 10 s of the simulated bench (plant_sim, seed 1, a sinusoidal drive force).
#include <benchmark/benchmark.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "lucid/estimator/agnostic_config.hpp"
#include "lucid/estimator/agnostic_setup.hpp"
#include "lucid/estimator/bench_config.hpp"
#include "lucid/estimator/bench_setup.hpp"
#include "lucid/estimator/ekf_setup.hpp"
#include "lucid/estimator/interaction_ekf.hpp"
#include "lucid/estimator/kalman_filter.hpp"
#include "lucid/estimator/robot_force_filter.hpp"
#include "lucid/plant_sim/sim_setup.hpp"

// glibc's own allocator entry points, under the interposed malloc below.
// NOLINTBEGIN(bugprone-reserved-identifier,readability-identifier-naming)
extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* __libc_calloc(std::size_t n, std::size_t size);
extern "C" void* __libc_realloc(void* p, std::size_t size);
// NOLINTEND(bugprone-reserved-identifier,readability-identifier-naming)

namespace {
long g_allocations = 0;  // every malloc, calloc and realloc of the process
}  // namespace

extern "C" void* malloc(std::size_t size) {
  ++g_allocations;
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t n, std::size_t size) {
  ++g_allocations;
  return __libc_calloc(n, size);
}
extern "C" void* realloc(void* p, std::size_t size) {
  ++g_allocations;
  return __libc_realloc(p, size);
}

namespace {

namespace est = lucid::estimator;
namespace bench = lucid::estimator::bench;
namespace sb = lucid::sensor_bit;

constexpr double kSeconds = 10.0;
constexpr int kWarmupTicks = 5000;  ///< 1 s: converged filters (and the covariance schedule engaged)

struct Data {
  lucid::SystemConfig config;
  std::vector<bench::Sample<double>> samples;
};

const Data& data() {
  static const Data d = [] {
    Data out;
    lucid::plant_sim::Simulation sim(lucid::plant_sim::simulation_params(out.config));
    const auto ticks = static_cast<int>(kSeconds * out.config.loop.rate_hz);
    for (int k = 0; k < ticks; ++k) {
      const auto m = sim.measure();
      out.samples.push_back({m.x_r, m.xd_r, m.xdd_r, m.f_r, m.x_h, m.xd_h, m.xdd_h, m.f_i, m.valid, m.fresh});
      sim.advance(40.0 * std::sin(2.0 * M_PI * 0.8 * sim.time_s()));
    }
    return out;
  }();
  return d;
}

template <typename Scalar>
bench::Sample<Scalar> cast_sample(const bench::Sample<double>& s) {
  return {Scalar(s.x_r),  Scalar(s.xd_r),  Scalar(s.xdd_r), Scalar(s.f_r), Scalar(s.x_h),
          Scalar(s.xd_h), Scalar(s.xdd_h), Scalar(s.f_i),   s.valid,       s.fresh};
}

/// Runs `step(i)` over the samples after the warm-up, starting again (untimed, with a new
/// estimator from `reset`) at the end; counts the allocations of the timed steps.
template <typename Reset, typename Step>
void run(benchmark::State& state, Reset reset, Step step) {
  const auto n = static_cast<int>(data().samples.size());
  reset();
  for (int i = 0; i < kWarmupTicks; ++i) step(i);
  int i = kWarmupTicks;
  long allocations = 0;
  for (auto _ : state) {
    if (i == n) {
      state.PauseTiming();
      reset();
      for (i = 0; i < kWarmupTicks; ++i) step(i);
      state.ResumeTiming();
    }
    const long before = g_allocations;
    step(i++);
    allocations += g_allocations - before;
  }
  state.counters["allocations_per_step"] =
      benchmark::Counter(static_cast<double>(allocations), benchmark::Counter::kAvgIterations);
  state.SetItemsProcessed(state.iterations());
}

template <typename Scalar>
void bench_model(benchmark::State& state, bool schedule) {
  bench::Config<Scalar> cfg = bench::cast_config<Scalar>(est::bench_config(data().config));
  cfg.reuse_covariance = schedule;
  std::vector<bench::Sample<Scalar>> samples;
  for (const auto& s : data().samples) samples.push_back(cast_sample<Scalar>(s));
  std::optional<bench::Estimator<Scalar>> e;
  bench::Output<Scalar> out{};
  run(
      state, [&] { e.emplace(cfg); },
      [&](int i) {
        e->step(samples[static_cast<std::size_t>(i)], out);
        benchmark::DoNotOptimize(out.f_i);
      });
  if (schedule) {  // on how many of the samples the schedule supplied the covariance, untimed
    e.emplace(cfg);
    for (const auto& sample : samples) e->step(sample, out);
    state.counters["reused_share"] =
        static_cast<double>(e->reused_covariance_ticks()) / static_cast<double>(samples.size());
  }
}
void bench_random_walk_double(benchmark::State& s) { bench_model<double>(s, false); }
void bench_random_walk_float(benchmark::State& s) { bench_model<float>(s, false); }
void bench_random_walk_schedule_double(benchmark::State& s) { bench_model<double>(s, true); }
void bench_random_walk_schedule_float(benchmark::State& s) { bench_model<float>(s, true); }
BENCHMARK(bench_random_walk_double);
BENCHMARK(bench_random_walk_float);
BENCHMARK(bench_random_walk_schedule_double);
BENCHMARK(bench_random_walk_schedule_float);

template <typename Scalar>
void agnostic_model(benchmark::State& state) {
  const auto& c = data().config;
  const est::agnostic::Config<Scalar> cfg =
      est::agnostic::cast_config<Scalar>(est::agnostic_config(c, 1.0 / c.loop.rate_hz));
  std::vector<est::agnostic::Sample<Scalar>> samples;
  const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
  for (const auto& s : data().samples) {
    const uint32_t usable = s.valid & s.fresh;
    const auto pick = [&](uint32_t bit, double v) { return (usable & bit) != 0U ? Scalar(v) : nan; };
    samples.push_back({pick(sb::kXr, s.x_r), pick(sb::kXdR, s.xd_r), pick(sb::kXddR, s.xdd_r),
                       (s.valid & sb::kFr) != 0U ? Scalar(s.f_r) : Scalar(0), pick(sb::kXh, s.x_h),
                       pick(sb::kXdH, s.xd_h), pick(sb::kXddH, s.xdd_h)});
  }
  std::optional<est::agnostic::Estimator<Scalar>> e;
  est::agnostic::Output<Scalar> out{};
  run(
      state, [&] { e.emplace(cfg); },
      [&](int i) {
        e->step(samples[static_cast<std::size_t>(i)], out);
        benchmark::DoNotOptimize(out.f_i);
      });
}
void agnostic_double(benchmark::State& s) { agnostic_model<double>(s); }
void agnostic_float(benchmark::State& s) { agnostic_model<float>(s); }
BENCHMARK(agnostic_double);
BENCHMARK(agnostic_float);

void interaction_ekf_double(benchmark::State& state) {
  lucid::SystemConfig c = data().config;
  c.estimator.model = "nonlinear";  // the EKF with the strap's parameters as states
  const est::ekf::Config<double> cfg = est::ekf_config(c);
  std::optional<est::ekf::Estimator<double>> e;
  est::ekf::Output<double> out{};
  run(
      state, [&] { e.emplace(cfg); },
      [&](int i) {
        e->step(data().samples[static_cast<std::size_t>(i)], out);
        benchmark::DoNotOptimize(out.f_i);
      });
}
BENCHMARK(interaction_ekf_double);

void robot_force_double(benchmark::State& state) {
  const auto& c = data().config;
  const auto model = est::robot_force::discrete<double>(
      {c.robot.mass_kg, c.estimator.position_std_m, c.estimator.velocity_std_m_per_s,
       c.estimator.acceleration_std_m_per_s2, c.estimator.force_std_n, c.estimator.robot_force_unmodelled_std_n,
       c.estimator.robot_force_jerk_std, c.estimator.robot_force_rate_std},
      1.0 / c.loop.rate_hz);
  std::vector<est::robot_force::Sample<double>> samples;
  const double nan = std::nan("");
  for (const auto& s : data().samples) {
    const uint32_t usable = s.valid & s.fresh;
    const auto pick = [&](uint32_t bit, double v) { return (usable & bit) != 0U ? v : nan; };
    samples.push_back({pick(sb::kXr, s.x_r), pick(sb::kXdR, s.xd_r), pick(sb::kXddR, s.xdd_r), pick(sb::kFr, s.f_r)});
  }
  std::optional<est::robot_force::Estimator<double>> e;
  est::robot_force::Output<double> out{};
  run(
      state, [&] { e.emplace(model, c.estimator.initial_force_std_n); },
      [&](int i) {
        e->step(samples[static_cast<std::size_t>(i)], out);
        benchmark::DoNotOptimize(out.f_r);
      });
}
BENCHMARK(robot_force_double);

/// The baseline: the bench filter with dynamic-size Eigen, the textbook way (the rows of the
/// sample stacked, S = H P Hᵀ + R, K from a Cholesky solve, Joseph form), started from lucid's
/// filter after the warm-up and fed the same rows and inputs (bench::select_rows).
class DynamicBenchFilter {
 public:
  explicit DynamicBenchFilter(const bench::Config<double>& c)
      : a_(c.model.a),
        b_(c.model.b),
        c_(c.model.c),
        d_(c.model.d),
        q_(c.model.q),
        r_(c.model.r),
        use_(c.use_bits),
        limits_(c.limits),
        fi_(bench::interaction_row(c.physical)) {}
  void start(const Eigen::VectorXd& x, const Eigen::MatrixXd& p) {
    x_ = x;
    p_ = p;
  }
  double step(const bench::Sample<double>& s) {
    Eigen::Matrix<double, bench::kRowCount, 1> z;
    double f_r = 0.0;
    uint32_t status = 0;
    const uint32_t mask = bench::select_rows(s, use_, limits_, last_f_r_, z, f_r, status);
    last_f_r_ = f_r;
    Eigen::VectorXd u(1);
    u(0) = f_r;
    x_ = a_ * x_ + b_ * u;
    p_ = a_ * p_ * a_.transpose() + q_;
    std::vector<int> rows;
    for (int j = 0; j < bench::kRowCount; ++j) {
      if ((mask >> j) & 1U) rows.push_back(j);
    }
    const auto m = static_cast<Eigen::Index>(rows.size());
    if (m > 0) {
      Eigen::MatrixXd h(m, x_.size());
      Eigen::MatrixXd r(m, m);
      Eigen::VectorXd nu(m);
      for (Eigen::Index i = 0; i < m; ++i) {
        h.row(i) = c_.row(rows[static_cast<std::size_t>(i)]);
        for (Eigen::Index k = 0; k < m; ++k)
          r(i, k) = r_(rows[static_cast<std::size_t>(i)], rows[static_cast<std::size_t>(k)]);
        nu(i) = z(rows[static_cast<std::size_t>(i)]) - c_.row(rows[static_cast<std::size_t>(i)]).dot(x_) -
                d_.row(rows[static_cast<std::size_t>(i)]).dot(u);
      }
      const Eigen::MatrixXd s_mat = h * p_ * h.transpose() + r;
      const Eigen::LLT<Eigen::MatrixXd> llt(s_mat);
      const Eigen::MatrixXd k = llt.solve(h * p_).transpose();
      x_ += k * nu;
      const Eigen::MatrixXd i_kh = Eigen::MatrixXd::Identity(x_.size(), x_.size()) - k * h;
      p_ = i_kh * p_ * i_kh.transpose() + k * r * k.transpose();
    }
    return fi_.dot(x_.transpose());
  }

 private:
  Eigen::MatrixXd a_, b_, c_, d_, q_, r_;
  uint32_t use_;
  bench::Limits<double> limits_;
  Eigen::Matrix<double, 1, bench::kStateSize> fi_;
  Eigen::VectorXd x_;
  Eigen::MatrixXd p_;
  double last_f_r_ = 0.0;
};

void dynamic_eigen_bench_double(benchmark::State& state) {
  const bench::Config<double> cfg = est::bench_config(data().config);
  const Eigen::Matrix<double, 1, bench::kStateSize> fi = bench::interaction_row(cfg.physical);
  std::optional<bench::Estimator<double>> lucid_filter;
  DynamicBenchFilter dynamic(cfg);
  bench::Output<double> out{};
  // Both start from lucid's filter after the warm-up.
  const auto start = [&] {
    lucid_filter.emplace(cfg);
    for (int i = 0; i < kWarmupTicks; ++i) lucid_filter->step(data().samples[static_cast<std::size_t>(i)], out);
    dynamic.start(lucid_filter->filter().state(), lucid_filter->filter().covariance());
  };
  run(state, start, [&](int i) {
    if (i < kWarmupTicks) return;  // the warm-up is lucid's (start)
    const double f_i = dynamic.step(data().samples[static_cast<std::size_t>(i)]);
    benchmark::DoNotOptimize(f_i);
  });
  // The same filter: f_i of both over the samples after the warm-up, untimed.
  start();
  double max_difference_n = 0.0;
  for (std::size_t i = kWarmupTicks; i < data().samples.size(); ++i) {
    lucid_filter->step(data().samples[i], out);
    const double lucid_f_i = fi.dot(lucid_filter->filter().state().transpose());
    max_difference_n = std::max(max_difference_n, std::fabs(dynamic.step(data().samples[i]) - lucid_f_i));
  }
  state.counters["max_difference_from_lucid_n"] = max_difference_n;
}
BENCHMARK(dynamic_eigen_bench_double);

/// Scaling (scripts/bench scaling): one predict + update of a generic linear filter with NX
/// states, NX / 2 measured rows (diagonal R) and one input, in lucid's fixed-size core and in
/// dynamic-size Eigen (the textbook joint update, as DynamicBenchFilter), on the same seeded
/// measurements. The model is random but fixed (seed 7) and stable: A = 0.98 I + 0.01 N(0, 1)
/// / sqrt(NX).
constexpr std::size_t kScalingSteps = 4096;

template <int NX>
struct ScalingModel {
  static constexpr int kRows = NX / 2;
  est::LinearModel<double, NX, 1, kRows> model;
  std::vector<Eigen::Matrix<double, kRows, 1>> z;
  std::vector<double> u;
  ScalingModel() {
    std::mt19937 rng(7);
    std::normal_distribution<double> normal(0.0, 1.0);
    for (int i = 0; i < NX; ++i) {
      for (int j = 0; j < NX; ++j) model.a(i, j) = (i == j ? 0.98 : 0.0) + 0.01 * normal(rng) / std::sqrt(NX);
      model.b(i, 0) = 0.01 * normal(rng);
    }
    for (int r = 0; r < kRows; ++r) {
      for (int j = 0; j < NX; ++j) model.c(r, j) = (j == 2 * r ? 1.0 : 0.1 * normal(rng));
    }
    model.q = Eigen::Matrix<double, NX, NX>::Identity() * 1e-4;
    model.r = Eigen::Matrix<double, kRows, kRows>::Identity() * 1e-2;
    model.rows = est::index_rows(model.r);
    Eigen::Matrix<double, NX, 1> x = Eigen::Matrix<double, NX, 1>::Zero();
    for (std::size_t k = 0; k < kScalingSteps; ++k) {
      const double uk = std::sin(0.01 * static_cast<double>(k));
      x = model.a * x + model.b * uk;
      for (int j = 0; j < NX; ++j) x(j) += 0.01 * normal(rng);
      Eigen::Matrix<double, kRows, 1> zk = model.c * x;
      for (int r = 0; r < kRows; ++r) zk(r) += 0.1 * normal(rng);
      z.push_back(zk);
      u.push_back(uk);
    }
  }
};

/// Steps over the scaling measurements (starting again, reset, after the last), counting heap
/// allocations; `step(k)` is one predict + update on measurement k.
template <int NX, typename Reset, typename Step>
void run_scaling(benchmark::State& state, Reset reset, Step step) {
  std::size_t k = 0;
  reset();
  long allocations = 0;
  for (auto _ : state) {
    if (k == kScalingSteps) {
      k = 0;
      reset();
    }
    const long before = g_allocations;
    step(k++);
    allocations += g_allocations - before;
  }
  state.counters["states"] = NX;
  state.counters["allocations_per_step"] =
      benchmark::Counter(static_cast<double>(allocations), benchmark::Counter::kAvgIterations);
}

template <int NX>
void state_size_lucid(benchmark::State& state) {
  static const ScalingModel<NX> m;
  using Filter = est::KalmanFilter<double, NX, 1, ScalingModel<NX>::kRows>;
  Filter kf;
  const uint32_t all = (1U << static_cast<unsigned>(ScalingModel<NX>::kRows)) - 1U;
  run_scaling<NX>(
      state, [&] { kf.reset(Filter::State::Zero(), Filter::Covariance::Identity()); },
      [&](std::size_t k) {
        typename Filter::Input u;
        u(0) = m.u[k];
        kf.predict(m.model, u);
        const auto r = kf.update(m.model, m.z[k], u, all);
        benchmark::DoNotOptimize(r.nis);
      });
}

template <int NX>
void state_size_dynamic(benchmark::State& state) {
  static const ScalingModel<NX> m;
  const Eigen::MatrixXd a = m.model.a, b = m.model.b, c = m.model.c, d = m.model.d, q = m.model.q, r = m.model.r;
  Eigen::VectorXd x;
  Eigen::MatrixXd p;
  run_scaling<NX>(
      state,
      [&] {
        x = Eigen::VectorXd::Zero(NX);
        p = Eigen::MatrixXd::Identity(NX, NX);
      },
      [&](std::size_t k) {
        Eigen::VectorXd u(1);
        u(0) = m.u[k];
        x = a * x + b * u;
        p = a * p * a.transpose() + q;
        const Eigen::VectorXd nu = m.z[k] - c * x - d * u;
        const Eigen::MatrixXd s_mat = c * p * c.transpose() + r;
        const Eigen::LLT<Eigen::MatrixXd> llt(s_mat);
        const Eigen::MatrixXd gain = llt.solve(c * p).transpose();
        x += gain * nu;
        const Eigen::MatrixXd i_kh = Eigen::MatrixXd::Identity(NX, NX) - gain * c;
        p = i_kh * p * i_kh.transpose() + gain * r * gain.transpose();
        benchmark::DoNotOptimize(x.data());
      });
}
BENCHMARK(state_size_lucid<4>);
BENCHMARK(state_size_dynamic<4>);
BENCHMARK(state_size_lucid<6>);
BENCHMARK(state_size_dynamic<6>);
BENCHMARK(state_size_lucid<8>);
BENCHMARK(state_size_dynamic<8>);
BENCHMARK(state_size_lucid<10>);
BENCHMARK(state_size_dynamic<10>);
BENCHMARK(state_size_lucid<12>);
BENCHMARK(state_size_dynamic<12>);

/// The bench model, the samples after the warm-up (rows, input, mask), the start state and
/// covariance, and lucid's f_i at each: the FilterPy run repeats the filter and times it.
int export_json(const std::string& path) {
  const bench::Config<double> cfg = est::bench_config(data().config);
  bench::Estimator<double> e(cfg);
  bench::Output<double> out{};
  for (int i = 0; i < kWarmupTicks; ++i) e.step(data().samples[static_cast<std::size_t>(i)], out);
  const auto matrix = [](const auto& m) {
    nlohmann::json rows = nlohmann::json::array();
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      nlohmann::json row = nlohmann::json::array();
      for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
      rows.push_back(row);
    }
    return rows;
  };
  nlohmann::json j;
  j["a"] = matrix(cfg.model.a);
  j["b"] = matrix(cfg.model.b);
  j["c"] = matrix(cfg.model.c);
  j["d"] = matrix(cfg.model.d);
  j["q"] = matrix(cfg.model.q);
  j["r"] = matrix(cfg.model.r);
  j["fi_row"] = matrix(bench::interaction_row(cfg.physical));
  j["x0"] = matrix(e.filter().state());
  j["p0"] = matrix(e.filter().covariance());
  nlohmann::json z = nlohmann::json::array(), u = nlohmann::json::array(), mask = nlohmann::json::array(),
                 f_i = nlohmann::json::array();
  double last_f_r = 0.0;
  const Eigen::Matrix<double, 1, bench::kStateSize> fi = bench::interaction_row(cfg.physical);
  for (std::size_t i = kWarmupTicks; i < data().samples.size(); ++i) {
    Eigen::Matrix<double, bench::kRowCount, 1> zi;
    double f_r = 0.0;
    uint32_t status = 0;
    const uint32_t m = bench::select_rows(data().samples[i], cfg.use_bits, cfg.limits, last_f_r, zi, f_r, status);
    last_f_r = f_r;
    e.step(data().samples[i], out);
    z.push_back(matrix(zi.transpose())[0]);
    u.push_back(f_r);
    mask.push_back(m);
    f_i.push_back(fi.dot(e.filter().state().transpose()));  // the filter's own (no output lead)
  }
  j["z"] = z;
  j["u"] = u;
  j["mask"] = mask;
  j["lucid_f_i"] = f_i;
  std::ofstream f(path);
  if (!f) {
    std::fprintf(stderr, "lucid-bench-kf-step: cannot write %s\n", path.c_str());
    return 1;
  }
  f << j.dump() << "\n";
  return f.good() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], "export") == 0) {
    if (argc != 3) {
      std::fprintf(stderr, "usage: %s export FILE\n", argv[0]);
      return 2;
    }
    return export_json(argv[2]);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
