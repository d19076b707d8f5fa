// SPDX-License-Identifier: MIT
// portable_tanh against the C library's tanh (an independent implementation), in ulp, over a
// dense grid and the special values.
#include "lucid/estimator/portable_math.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

namespace lucid::estimator {
namespace {

template <typename Scalar>
double ulps(Scalar got, Scalar want) {
  const Scalar ulp = std::nextafter(std::fabs(want), std::numeric_limits<Scalar>::infinity()) - std::fabs(want);
  return static_cast<double>(std::fabs(got - want) / ulp);
}

template <typename Scalar>
double worst_ulps(double from, double to, int n) {
  double worst = 0.0;
  for (int i = 0; i <= n; ++i) {
    const auto x = static_cast<Scalar>(from + (to - from) * i / n);
    worst = std::max(worst, ulps(portable_tanh(x), static_cast<Scalar>(std::tanh(static_cast<long double>(x)))));
  }
  return worst;
}

TEST(PortableTanh, FloatIsWithinFourUlpOfTheLibrary) {
  EXPECT_LE(worst_ulps<float>(-30.0, 30.0, 600001), 4.0);
  EXPECT_LE(worst_ulps<float>(-1e-3, 1e-3, 20001), 4.0);  // where 1 - e would cancel
  EXPECT_LE(worst_ulps<float>(0.15, 0.2, 20001), 4.0);    // around the range reduction's switch (ln2/4)
}

TEST(PortableTanh, DoubleIsWithinEightUlpOfTheLibrary) {
  EXPECT_LE(worst_ulps<double>(-30.0, 30.0, 600001), 8.0);
  EXPECT_LE(worst_ulps<double>(-1e-6, 1e-6, 20001), 8.0);
  EXPECT_LE(worst_ulps<double>(0.15, 0.2, 20001), 8.0);
}

TEST(PortableTanh, SpecialValues) {
  EXPECT_EQ(portable_tanh(0.0F), 0.0F);
  EXPECT_TRUE(std::signbit(portable_tanh(-0.0)));
  EXPECT_EQ(portable_tanh(1e-30F), 1e-30F);
  EXPECT_EQ(portable_tanh(std::numeric_limits<double>::infinity()), 1.0);
  EXPECT_EQ(portable_tanh(-std::numeric_limits<float>::infinity()), -1.0F);
  EXPECT_EQ(portable_tanh(std::numeric_limits<float>::max()), 1.0F);
  EXPECT_TRUE(std::isnan(portable_tanh(std::nan(""))));
  EXPECT_TRUE(std::isnan(portable_tanh(std::nanf(""))));
  // Odd, and monotone across the saturation threshold.
  for (const float x : {0.1F, 0.5F, 2.0F, 9.0F}) EXPECT_EQ(portable_tanh(-x), -portable_tanh(x));
  EXPECT_LE(portable_tanh(9.0999F), portable_tanh(9.1F));
  EXPECT_LE(portable_tanh(19.999), portable_tanh(20.0));
}

}  // namespace
}  // namespace lucid::estimator
