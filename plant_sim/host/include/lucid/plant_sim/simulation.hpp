// SPDX-License-Identifier: MIT
#pragma once
// One simulated bench: plant + human force + sensors, advanced one control tick at a time.
// No I/O and no clocks: the process (or an in-process test) decides when to tick.
//
//   tick k:  measure() -> sensor reading and truth at t_k
//            advance(f_cmd) -> integrate [t_k, t_k+1] with the command held (ZOH)

#include <cstdint>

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
        f_h_now_(p_.human_force(0.0)) {
    // Preload: the strap starts stretched by initial_force / K, both masses at rest.
    state_.x_r = deflection_for(p.initial_force_n);
    state_.x_h = 0.0;
  }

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

  /// Integrates to t_k+1 with f_cmd (saturated by the actuator) and moves to tick k+1.
  /// The human force over the sub-steps comes from a walk of its sines (SumOfSines::Walk): as
  /// 2 substeps + 1 sine evaluations per term it was 31 % of a closed-loop tick (perf).
  void advance(double f_cmd) {
    f_cmd_ = f_cmd;
    SumOfSines::Walk walk(p_.human_force, half_step_, time_s());
    state_ = plant_.tick_walking(state_, dt_s_, p_.substeps, f_cmd, [&walk] { return walk.next(); });
    ++seq_;
    f_h_now_ = p_.human_force(time_s());
  }

 private:
  SimulationParams p_;
  TwoMassPlant plant_;
  SensorModel sensors_;
  double dt_s_;
  SumOfSines::Rotation half_step_;  ///< the human force's sines turned by half a sub-step
  double f_h_now_;                  ///< f_h at time_s(), exactly (truth() and the metrics use it)
  PlantState state_{};
  double f_cmd_ = 0.0;
  int64_t seq_ = 0;
};

}  // namespace lucid::plant_sim
