// SPDX-License-Identifier: MIT
// Requested gains pass the same ranges as the configuration (issue "Fail-safe defects", point 8).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "lucid/config/config.hpp"
#include "lucid/controller/setup.hpp"

namespace lucid::controller {
namespace {

Gains<double> nominal() { return {16.0, 0.0, 300.0, 8.0, 0.01}; }

TEST(GainsRange, TheConfiguredGainsPass) { EXPECT_EQ(gains_range_error(SystemConfig{}, nominal()), ""); }

TEST(GainsRange, EveryValueTheConfigForbidsIsRefusedNamingFieldValueAndRange) {
  const SystemConfig c;
  struct Case {
    Gains<double> g;
    const char* text;
  };
  auto with = [](int field, double v) {
    Gains<double> g = nominal();
    double* const f[] = {&g.robot_mass_kg, &g.kp_acc_kg, &g.ki_acc_n_s_per_m, &g.kp_force, &g.kd_force_s};
    *f[field] = v;
    return g;
  };
  const Case cases[] = {
      {with(0, -16.0), "robot_mass_kg = -16 is out of range: allowed [0.01, 1000] kg (as robot.mass_kg)"},
      {with(0, 0.0), "robot_mass_kg = 0 is out of range: allowed [0.01, 1000] kg (as robot.mass_kg)"},
      {with(0, 1e-300), "robot_mass_kg = 1e-300 is out of range: allowed [0.01, 1000] kg"},
      {with(3, -0.5), "kp_force = -0.5 is out of range: allowed [0, 1e+06] (as controller.kp_force)"},
      {with(4, -0.01), "kd_force_s = -0.01 is out of range: allowed [0, 1e+06] s (as controller.kd_force_s)"},
      {with(2, -1.0), "ki_acc_n_s_per_m = -1 is out of range"},
      {with(1, std::numeric_limits<double>::quiet_NaN()), "kp_acc_kg = nan: not finite"},
      {with(3, std::numeric_limits<double>::infinity()), "kp_force = inf: not finite"},
  };
  for (const Case& k : cases) {
    const std::string why = gains_range_error(c, k.g);
    EXPECT_NE(why.find(k.text), std::string::npos) << "got: " << why << "\nwant: " << k.text;
  }
}

}  // namespace
}  // namespace lucid::controller
