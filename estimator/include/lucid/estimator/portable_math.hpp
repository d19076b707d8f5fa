// SPDX-License-Identifier: MIT
#pragma once
// tanh from + - * / alone, so the board (newlib on the Cortex-M4F) and the host (glibc) compute
// it bit for bit alike: the libraries' own tanhf differ in the last bit on some inputs, which
// is enough to part a float filter's trajectories. Built with -ffp-contract=off (as the
// firmware and its host check are), IEEE arithmetic makes every step below identical.
//
//   tanh(x) = -expm1(-2|x|) / (2 + expm1(-2|x|)), with the sign of x
//   expm1(y), y <= 0: y = k ln2 + r (Cody-Waite, |r| <= ln2/2), expm1(r) by its Taylor series
//   (Horner on 1/n!: 9 terms in float, 14 in double), then 2^k (1 + expm1(r)) - 1 with 2^k built from
//   its exponent bits.
// Accuracy against the C library's tanh (tests/estimator/portable_math_test.cpp): within
// 4 ulp in float and 8 ulp in double over [-30, 30]. Portable: no heap, no libm beyond fabs.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace lucid::estimator {

namespace detail {

/// 2^k for k in [-60, 0] (a normal number in float and in double).
template <typename Scalar>
Scalar pow2(int k) {
  if constexpr (std::is_same_v<Scalar, float>) {
    const uint32_t bits = static_cast<uint32_t>(k + 127) << 23U;
    float v;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  } else {
    const uint64_t bits = static_cast<uint64_t>(k + 1023) << 52U;
    double v;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
}

/// 1/n!, n = 0 .. 14.
inline constexpr double kInverseFactorial[] = {1.0,
                                               1.0,
                                               1.0 / 2,
                                               1.0 / 6,
                                               1.0 / 24,
                                               1.0 / 120,
                                               1.0 / 720,
                                               1.0 / 5040,
                                               1.0 / 40320,
                                               1.0 / 362880,
                                               1.0 / 3628800,
                                               1.0 / 39916800,
                                               1.0 / 479001600,
                                               1.0 / 6227020800,
                                               1.0 / 87178291200};

/// expm1(y) for y in [-40, 0].
template <typename Scalar>
Scalar expm1_nonpositive(Scalar y) {
  static_assert(std::is_same_v<Scalar, float> || std::is_same_v<Scalar, double>, "float or double");
  constexpr bool kFloat = std::is_same_v<Scalar, float>;
  constexpr Scalar kHalfLn2 = Scalar(0.34657359027997265);
  constexpr Scalar kInvLn2 = Scalar(1.4426950408889634);
  // ln2 split so that k * kLn2Hi is exact for |k| <= 60 (its low bits are zero).
  constexpr Scalar kLn2Hi = kFloat ? Scalar(0.693145751953125) : Scalar(0.6931471803691238);
  constexpr Scalar kLn2Lo = kFloat ? Scalar(1.428606765330187e-06) : Scalar(1.9082149292705877e-10);
  int k = 0;
  Scalar r = y;
  if (y < -kHalfLn2) {
    k = -static_cast<int>(-y * kInvLn2 + Scalar(0.5));  // nearest integer (y < 0)
    const auto kf = static_cast<Scalar>(k);
    r = (y - kf * kLn2Hi) - kf * kLn2Lo;
  }
  // Taylor series of expm1(r) = r/1! + r^2/2! + ..., Horner from the highest term (no division).
  constexpr int kTerms = kFloat ? 9 : 14;
  Scalar p = static_cast<Scalar>(kInverseFactorial[kTerms]);
  for (int n = kTerms - 1; n >= 1; --n) p = p * r + static_cast<Scalar>(kInverseFactorial[n]);
  const Scalar em1 = p * r;
  if (k == 0) return em1;
  return pow2<Scalar>(k) * (Scalar(1) + em1) - Scalar(1);
}

}  // namespace detail

/// tanh(x), bit for bit the same on every IEEE platform (see the top of this file).
template <typename Scalar>
[[nodiscard]] Scalar portable_tanh(Scalar x) {
  const Scalar a = std::fabs(x);
  if (!(a > Scalar(0))) return x;  // NaN, +0 and -0 as they are
  // Beyond 20 (double) or 9.1 (float) tanh rounds to 1.
  constexpr Scalar kSaturate = std::is_same_v<Scalar, float> ? Scalar(9.1) : Scalar(20);
  Scalar t;
  if (a >= kSaturate) {
    t = Scalar(1);
  } else {
    const Scalar e = detail::expm1_nonpositive<Scalar>(Scalar(-2) * a);
    t = -e / (Scalar(2) + e);
  }
  return x < Scalar(0) ? -t : t;
}

}  // namespace lucid::estimator
