// SPDX-License-Identifier: MIT
#pragma once
// Host side: every estimator model behind one interface, selected by estimator.model. Used by
// lucid-estimator (live), the in-process tools and the sensitivity study, so all run the same
// code. The per-sample step allocates nothing; make_estimator() allocates once at setup.

#include <cstdint>
#include <memory>

#include "lucid/config/config.hpp"
#include "lucid/estimator/bench_estimator.hpp"

namespace lucid::estimator {

/// Model codes (equal estimate_t.MODEL_*).
namespace model_code {
constexpr int8_t kBenchRandomWalk = 1;
constexpr int8_t kAgnostic = 2;
constexpr int8_t kEkf = 3;
constexpr int8_t kRobotForce = 4;
}  // namespace model_code

constexpr int kMaxStates = 12;

/// One estimate, whatever the model. NaN where a model does not estimate a quantity.
struct AnyOutput {
  double f_i, fd_i, f_h, var_f_i;
  double xd_r, xdd_r, xd_h, xdd_h;
  double nis;
  int nis_dof;
  uint32_t status;  ///< estimate_status::*
  int8_t model;     ///< model_code::*
  int state_len;
  double state[kMaxStates];
  double var_state[kMaxStates];
};

/// A model's tare (agnostic_model.hpp's TareStatus, and kUnsupported for models without one;
/// values equal estimator_status_t.TARE_*).
enum class TareState : int8_t {
  kUnsupported = -1,
  kNone,
  kRunning,
  kDone,
  kMoved,
  kNoReference,
  kImplausible,
  kCancelled
};
struct TareReport {
  TareState state = TareState::kUnsupported;
  double correction_n = 0.0;  ///< added to f_i while a tare holds (its target while it fades in), N
  double offset_std_n = 0.0;  ///< the session offset's std in var_f_i now, N
};

class AnyEstimator {
 public:
  virtual ~AnyEstimator() = default;
  /// Starts a tare over the next `samples` samples (the agnostic model only); no heap.
  virtual TareState begin_tare(int64_t /*samples*/) { return TareState::kUnsupported; }
  [[nodiscard]] virtual TareReport tare() const { return {}; }
  /// Ends a running tare without a new correction.
  virtual void cancel_tare() {}
  /// One sample taken `elapsed_ticks` after the previous one.
  virtual void step(const bench::Sample<double>& s, int64_t elapsed_ticks, AnyOutput& out) = 0;
  [[nodiscard]] virtual int64_t resets() const = 0;
  /// Forgets everything (a new sample stream started); no heap.
  virtual void restart() = 0;
};

/// How a model runs, where that is not part of the configuration: choices that change what it
/// estimates by rounding only.
struct EstimatorOptions {
  /// The bench model takes its posterior covariance from a CovarianceSchedule, as the board
  /// does: about 3x faster on this host, within 4e-6 N of the computed filter in double
  /// (BenchEstimator.TheCovarianceScheduleGivesTheComputedEstimateInDouble). Other models
  /// compute it as always.
  bool reuse_covariance = false;
};

/// The model of estimator.model; throws ConfigError for a bad configuration.
[[nodiscard]] std::unique_ptr<AnyEstimator> make_estimator(const SystemConfig& c, const EstimatorOptions& options = {});

}  // namespace lucid::estimator
