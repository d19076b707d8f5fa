// SPDX-License-Identifier: MIT
#pragma once
// The CONFIG frame of a lucid configuration: what lucid-hw-bridge sends the board on connect.

#include "lucid/config/config.hpp"
#include "lucid/link/frames.hpp"

namespace lucid::hw_bridge {

/// The model, gains, limits and [board] keys of `c` as a CONFIG payload (floats).
/// Throws ConfigError naming the key when a value cannot be carried (the board runs the bench
/// and the agnostic models only, and compensates no per-row delays).
[[nodiscard]] link::ConfigPayload config_payload(const SystemConfig& c);

/// The [calibration] of `c` as a MODEL payload: what the board's attachment-agnostic estimator
/// needs (sent before a CONFIG whose estimator_model is agnostic). Throws ConfigError naming the
/// key when a value cannot be carried.
[[nodiscard]] link::ModelPayload model_payload(const SystemConfig& c);

/// The configuration key MODEL field `index` (visit order, a NACK's detail) stands for; "" past the end.
[[nodiscard]] const char* model_field_key(int32_t index);

/// The configuration key CONFIG field `index` (visit order, a NACK's detail) stands for; ""
/// past the end. Choices are sent as their index, estimator.measurements as sensor bits, and
/// controller.mode as the autostart mode (0 when controller.autostart is false).
[[nodiscard]] const char* config_field_key(int32_t index);

/// How many fields a CONFIG has.
[[nodiscard]] int32_t config_field_count();

}  // namespace lucid::hw_bridge
