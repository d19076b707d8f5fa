// SPDX-License-Identifier: MIT
#pragma once
// Emulated bench sensors: encoder quantisation, seeded Gaussian noise, IMUs sampled at their
// own rate under the loop (held in between, `fresh` bit only on new samples), an optional
// load cell, and a transport delay of whole ticks. The delay buffer is sized once at
// construction; measure() never allocates.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "lucid/core/sensor_bits.hpp"

namespace lucid::plant_sim {

struct SensorParams {
  double loop_rate_hz = 5000.0;
  double imu_rate_hz = 400.0;
  double encoder_resolution_m = 1e-6;
  double velocity_noise_m_per_s = 1e-3;
  double acceleration_noise_m_per_s2 = 0.05;
  double force_noise_n = 0.5;
  double delay_s = 0.0;  ///< transport delay of every channel
  // Extra delays of single channel groups, on top of delay_s (thesis Figs. 3.10/3.11):
  double position_delay_s = 0.0;      ///< x_r, x_h
  double velocity_delay_s = 0.0;      ///< xd_r, xd_h
  double acceleration_delay_s = 0.0;  ///< xdd_r, xdd_h (the IMUs)
  double force_delay_s = 0.0;         ///< f_i (the load cell)
  // What differs between sessions of one bench:
  double robot_position_offset_m = 0.0;  ///< the robot encoder's zero, added to x_r
  double human_position_offset_m = 0.0;  ///< the human-side encoder's zero, added to x_h
  double robot_force_offset_n = 0.0;     ///< the f_r sensor's offset, added to f_r
  bool load_cell_fitted = true;
  bool human_sensors_fitted = true;
  uint64_t seed = 1;
};

/// True values at one tick.
struct TrueSignals {
  double x_r, xd_r, xdd_r, f_r, x_h, xd_h, xdd_h, f_i;
};

/// What the sensors report at one tick (fields of sensor_sample_t).
struct Measured {
  double x_r, xd_r, xdd_r, f_r, x_h, xd_h, xdd_h, f_i;
  uint32_t valid;
  uint32_t fresh;
};

class SensorModel {
 public:
  explicit SensorModel(const SensorParams& p)
      : p_(p),
        rng_(p.seed),
        delay_ticks_(ticks(p.delay_s)),
        extra_{ticks(p.position_delay_s), ticks(p.velocity_delay_s), ticks(p.acceleration_delay_s),
               ticks(p.force_delay_s)},
        buffer_(delay_ticks_ + std::max({extra_[0], extra_[1], extra_[2], extra_[3]}) + 1) {
    valid_ = sensor_bit::kXr | sensor_bit::kXdR | sensor_bit::kXddR | sensor_bit::kFr;
    if (p.human_sensors_fitted) valid_ |= sensor_bit::kXh | sensor_bit::kXdH | sensor_bit::kXddH;
    if (p.load_cell_fitted) valid_ |= sensor_bit::kFi;
  }

  [[nodiscard]] std::size_t delay_ticks() const { return delay_ticks_; }

  /// Samples the sensors at one tick and returns what the loop sees (delayed by delay_ticks).
  /// Random numbers are drawn in a fixed order (the IMUs' only when they sample: the draws were
  /// most of the plant's cost), so runs with one seed are identical.
  [[nodiscard]] Measured measure(const TrueSignals& t) {
    const double vn_r = normal_(rng_) * p_.velocity_noise_m_per_s;
    const double vn_h = normal_(rng_) * p_.velocity_noise_m_per_s;
    const double fn = normal_(rng_) * p_.force_noise_n;

    Measured m{};
    m.valid = valid_;
    m.fresh =
        sensor_bit::kXr | sensor_bit::kXdR | sensor_bit::kFr | sensor_bit::kXh | sensor_bit::kXdH | sensor_bit::kFi;
    m.x_r = quantise(t.x_r + p_.robot_position_offset_m);
    m.xd_r = t.xd_r + vn_r;
    m.f_r = t.f_r + p_.robot_force_offset_n;
    m.x_h = quantise(t.x_h + p_.human_position_offset_m);
    m.xd_h = t.xd_h + vn_h;
    m.f_i = t.f_i + fn;
    // IMU: a new sample whenever its phase passes a whole period; held in between.
    imu_phase_ += p_.imu_rate_hz / p_.loop_rate_hz;
    if (first_ || imu_phase_ >= 1.0) {
      if (!first_) imu_phase_ -= 1.0;
      first_ = false;
      imu_r_ = t.xdd_r + normal_(rng_) * p_.acceleration_noise_m_per_s2;
      imu_h_ = t.xdd_h + normal_(rng_) * p_.acceleration_noise_m_per_s2;
      m.fresh |= sensor_bit::kXddR | sensor_bit::kXddH;
    }
    m.xdd_r = imu_r_;
    m.xdd_h = imu_h_;
    m.fresh &= m.valid;
    if (!p_.human_sensors_fitted) m.x_h = m.xd_h = m.xdd_h = std::nan("");
    if (!p_.load_cell_fitted) m.f_i = std::nan("");

    // Delays: a ring of the undelayed readings; each channel group reads its own age.
    buffer_[head_] = m;
    const std::size_t newest = head_;
    head_ = (head_ + 1) % buffer_.size();
    if (filled_ < buffer_.size()) ++filled_;
    const auto aged = [&](std::size_t age) -> const Measured* {
      if (age >= filled_) return nullptr;  // nothing that old has arrived yet
      return &buffer_[(newest + buffer_.size() - age) % buffer_.size()];
    };
    const Measured* base = aged(delay_ticks_);
    if (base == nullptr) {
      Measured none = buffer_[(newest + buffer_.size() - (filled_ - 1)) % buffer_.size()];
      none.fresh = 0;  // report the oldest known, not fresh
      return none;
    }
    Measured out = *base;  // f_r and the bits follow the common delay
    out.fresh &= ~(sensor_bit::kXr | sensor_bit::kXh | sensor_bit::kXdR | sensor_bit::kXdH | sensor_bit::kXddR |
                   sensor_bit::kXddH | sensor_bit::kFi);
    const auto take = [&](std::size_t group, uint32_t bits, auto assign) {
      const Measured* src = aged(delay_ticks_ + extra_[group]);
      if (src == nullptr) return;  // not yet arrived: stale value, not fresh
      assign(*src);
      out.fresh |= src->fresh & bits;
    };
    take(0, sensor_bit::kXr | sensor_bit::kXh, [&](const Measured& s) {
      out.x_r = s.x_r;
      out.x_h = s.x_h;
    });
    take(1, sensor_bit::kXdR | sensor_bit::kXdH, [&](const Measured& s) {
      out.xd_r = s.xd_r;
      out.xd_h = s.xd_h;
    });
    take(2, sensor_bit::kXddR | sensor_bit::kXddH, [&](const Measured& s) {
      out.xdd_r = s.xdd_r;
      out.xdd_h = s.xdd_h;
    });
    take(3, sensor_bit::kFi, [&](const Measured& s) { out.f_i = s.f_i; });
    return out;
  }

 private:
  [[nodiscard]] std::size_t ticks(double seconds) const {
    return static_cast<std::size_t>(std::lround(seconds * p_.loop_rate_hz));
  }

  [[nodiscard]] double quantise(double x) const {
    if (p_.encoder_resolution_m <= 0.0) return x;
    return std::round(x / p_.encoder_resolution_m) * p_.encoder_resolution_m;
  }

  SensorParams p_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::size_t delay_ticks_;
  std::size_t extra_[4];  ///< position, velocity, acceleration, force
  std::vector<Measured> buffer_;
  std::size_t head_ = 0;
  std::size_t filled_ = 0;
  uint32_t valid_ = 0;
  bool first_ = true;
  double imu_phase_ = 0.0;
  double imu_r_ = 0.0;
  double imu_h_ = 0.0;
};

}  // namespace lucid::plant_sim
