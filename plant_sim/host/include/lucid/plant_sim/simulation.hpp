// SPDX-License-Identifier: MIT
#pragma once
// One simulated bench: plant + human force + sensors, advanced one control tick at a time.
// No I/O and no clocks: the process (or an in-process test) decides when to tick.
//
//   tick k:  measure() -> sensor reading and truth at t_k
//            advance(f_cmd) -> integrate [t_k, t_k+1] with the command held (ZOH): the exact
//            linear map of exact_tick.hpp when the plant is linear, RK4 otherwise

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "lucid/plant_sim/exact_tick.hpp"
#include "lucid/plant_sim/sensor_model.hpp"
#include "lucid/plant_sim/two_mass_plant.hpp"

namespace lucid::plant_sim {

struct SimulationParams {
  PlantParams plant;
  SensorParams sensors;
  SumOfSines human_force;
  double loop_rate_hz = 5000.0;
  int substeps = 4;
  double initial_force_n = 0.0;  ///< spring preload at t = 0
  /// A linear plant (ExactTick::applies) is stepped by its exact map; false: RK4 always.
  bool exact_when_linear = true;
};

struct TickTruth {
  int64_t seq = 0;
  double t_s = 0.0;
  PlantState state{};
  PlantOutputs out{};
  double f_h = 0.0;
  double f_cmd = 0.0;  ///< command in effect over the previous interval (after saturation)
};

class Simulation {
 public:
  explicit Simulation(const SimulationParams& p)
      : p_(p),
        plant_(p.plant),
        sensors_(p.sensors),
        dt_s_(1.0 / p.loop_rate_hz),
        half_step_(p_.human_force.rotation(0.5 * dt_s_ / p.substeps)),
        tick_step_(p_.human_force.rotation(dt_s_)),
        phase_(p_.human_force.phase_at(0.0)),
        f_h_now_(p_.human_force(0.0)) {
    if (p.exact_when_linear && ExactTick::applies(p.plant)) {
      exact_.emplace(p.plant, dt_s_, p.substeps);
      const SumOfSines& f = p_.human_force;
      constant_forcing_ = exact_->constant_response() * f.offset_n();
      sin_forcing_.fill(ExactTick::Vector::Zero());
      cos_forcing_.fill(ExactTick::Vector::Zero());
      for (std::size_t i = 0; i < f.count(); ++i) {
        const ExactTick::SineResponse r = exact_->sine_response(f.omega_rad_per_s(i));
        sin_forcing_[i] = r.sin_weight * f.amplitude_n(i);
        cos_forcing_[i] = r.cos_weight * f.amplitude_n(i);
      }
    } else {
      f_h_.assign(2 * static_cast<std::size_t>(p.substeps) + 1, 0.0);
    }
    // Preload: the strap starts stretched by initial_force / K, both masses at rest.
    state_.x_r = deflection_for(p.initial_force_n);
    state_.x_h = 0.0;
  }

  /// The human force's walk starts again from an exact phase this often (SumOfSines::Phase).
  /// A rotation rounds by a few ulp: 1000 ticks of one rotation (the exact map) keep it within
  /// ~1e-13 of each amplitude, of 2 substeps rotations (RK4) ~1e-12 at 4 substeps and ~2e-10
  /// at the most, 1000 substeps.
  static constexpr int64_t kReanchorTicks = 1000;

  /// The strap deflection that carries `force` (bisection: every spring shape is monotonic).
  [[nodiscard]] double deflection_for(double force) const {
    const auto spring = plant_.spring();
    double lo = -1.0, hi = 1.0;
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      (spring.force(mid) < force ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  }

  [[nodiscard]] int64_t seq() const { return seq_; }
  [[nodiscard]] double time_s() const { return static_cast<double>(seq_) * dt_s_; }
  [[nodiscard]] double dt_s() const { return dt_s_; }
  [[nodiscard]] const PlantState& state() const { return state_; }
  [[nodiscard]] const TwoMassPlant& plant() const { return plant_; }

  /// Truth at t_k (does not consume noise).
  [[nodiscard]] TickTruth truth() const {
    return {seq_, time_s(), state_, plant_.outputs(state_, f_cmd_, f_h_now_), f_h_now_, plant_.saturate(f_cmd_)};
  }

  /// Sensor reading at t_k; call once per tick, before advance().
  [[nodiscard]] Measured measure() {
    const TickTruth t = truth();
    return sensors_.measure(
        {t.state.x_r, t.state.xd_r, t.out.xdd_r, t.out.f_r, t.state.x_h, t.state.xd_h, t.out.xdd_h, t.out.f_i});
  }

  /// True when advance() uses the exact linear map (ExactTick), false for RK4.
  [[nodiscard]] bool exact() const { return exact_.has_value(); }

  /// Integrates to t_k+1 with f_cmd (saturated by the actuator) and moves to tick k+1.
  /// f_h is walked (SumOfSines::rotate) from tick to tick, started again every kReanchorTicks:
  /// 3 sines per term and tick were a quarter of the plant's cost. The exact map takes each
  /// term's forcing from its phase (ExactTick::sine_response); RK4 its values every half sub-step.
  void advance(double f_cmd) {
    f_cmd_ = f_cmd;
    const SumOfSines& f = p_.human_force;
    if (exact_) {
      ExactTick::Vector forcing = constant_forcing_;
      for (std::size_t i = 0; i < f.count(); ++i) {
        forcing += sin_forcing_[i] * phase_.sin[i] + cos_forcing_[i] * phase_.cos[i];
      }
      state_ = exact_->step_forced(state_, plant_.saturate(f_cmd), forcing);
      f.rotate(phase_, tick_step_);
    } else {
      f_h_[0] = f_h_now_;
      for (std::size_t j = 1; j < f_h_.size(); ++j) {
        f.rotate(phase_, half_step_);
        f_h_[j] = f.value(phase_);
      }
      state_ = plant_.tick_sampled(state_, dt_s_, p_.substeps, f_cmd, f_h_.data());
    }
    ++seq_;
    if (--reanchor_in_ == 0) {
      phase_ = f.phase_at(time_s());
      reanchor_in_ = kReanchorTicks;
    }
    f_h_now_ = f.value(phase_);
  }

 private:
  SimulationParams p_;
  TwoMassPlant plant_;
  SensorModel sensors_;
  double dt_s_;
  SumOfSines::Rotation half_step_;        ///< the human force's sines turned by half a sub-step (RK4)
  SumOfSines::Rotation tick_step_;        ///< ... and by a tick (the exact map)
  SumOfSines::Phase phase_;               ///< the walk's phase, at time_s() between ticks
  int64_t reanchor_in_ = kReanchorTicks;  ///< ticks until the walk's phase is started again
  std::vector<double> f_h_;               ///< RK4: f_h over the tick being advanced, every half sub-step
  double f_h_now_;                        ///< f_h at time_s() (truth() and the metrics use it)
  std::optional<ExactTick> exact_;        ///< the linear plant's map, or none: RK4
  ExactTick::Vector constant_forcing_ = ExactTick::Vector::Zero();      ///< f_h's offset over a tick
  std::array<ExactTick::Vector, SumOfSines::kMaxTerms> sin_forcing_{};  ///< each term's, times sin(theta)
  std::array<ExactTick::Vector, SumOfSines::kMaxTerms> cos_forcing_{};  ///< ... and times cos(theta)
  PlantState state_{};
  double f_cmd_ = 0.0;
  int64_t seq_ = 0;
};

}  // namespace lucid::plant_sim
