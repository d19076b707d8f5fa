// SPDX-License-Identifier: MIT
#pragma once
// Sensor channel bits and estimate status bits as the portable cores see them. They equal the
// constants of lucid::sensor_sample_t / lucid::estimate_t (checked by static_assert where the
// LCM types are used), so the cores need no LCM headers.

#include <cstdint>

namespace lucid {

namespace sensor_bit {
constexpr uint32_t kXr = 1U;
constexpr uint32_t kXdR = 2U;
constexpr uint32_t kXddR = 4U;
constexpr uint32_t kFr = 8U;
constexpr uint32_t kXh = 16U;
constexpr uint32_t kXdH = 32U;
constexpr uint32_t kXddH = 64U;
constexpr uint32_t kFi = 128U;
/// The channels an estimator may take as measurements (f_r is its input).
constexpr uint32_t kMeasured = kXr | kXdR | kXddR | kXh | kXdH | kXddH | kFi;
}  // namespace sensor_bit

namespace estimate_status {
constexpr uint32_t kRejectedSample = 1U;
constexpr uint32_t kGatedOutlier = 2U;
constexpr uint32_t kDiverged = 4U;
constexpr uint32_t kStaleInput = 8U;
constexpr uint32_t kNotInitialised = 16U;
}  // namespace estimate_status

}  // namespace lucid
