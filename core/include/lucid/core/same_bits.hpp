// SPDX-License-Identifier: MIT
#pragma once
// Two doubles with the same bits (a retry of one message, not a second one with other values).
// Unlike ==, NaN equals the same NaN and -0 differs from +0. No heap, no I/O: MCU-portable.

#include <cstdint>
#include <cstring>

namespace lucid {

[[nodiscard]] inline bool same_bits(double a, double b) {
  std::uint64_t ua = 0;
  std::uint64_t ub = 0;
  std::memcpy(&ua, &a, sizeof a);
  std::memcpy(&ub, &b, sizeof b);
  return ua == ub;
}

}  // namespace lucid
