// SPDX-License-Identifier: MIT
// The sensitivity study's goal on a subset of its conditions (shorter runs): where the thesis's
// linear filter is badly off (a wrong stiffness, a nonlinear strap), the robust models are not.
#include "lucid/tools/sensitivity.hpp"

#include <gtest/gtest.h>

namespace lucid::tools {
namespace {

TEST(Sensitivity, RobustModelsStayAccurateWhereTheLinearFilterFails) {
  SystemConfig base;
  base.plant_sim.duration_s = 4.0;
  int checked = 0;
  for (const auto& condition : thesis_conditions()) {
    if (condition.name != "K x2.5" && condition.name != "cubic spring" && condition.name != "quintic spring") {
      continue;
    }
    ++checked;
    for (const auto& model : sensitivity_models()) {
      const auto r = run_sensitivity(base, condition, model);
      if (model.robust) {
        EXPECT_LT(r.percent, 5.0) << condition.name << " / " << model.name;
      } else {
        EXPECT_GT(r.percent, 20.0) << condition.name << " / " << model.name;
      }
    }
  }
  EXPECT_EQ(checked, 3);
}

TEST(Sensitivity, NominalConditionIsEasyForEveryModel) {
  SystemConfig base;
  base.plant_sim.duration_s = 3.0;
  const auto conditions = thesis_conditions();
  ASSERT_EQ(conditions.front().name, "nominal");
  for (const auto& model : sensitivity_models()) {
    EXPECT_LT(run_sensitivity(base, conditions.front(), model).percent, 3.0) << model.name;
  }
}

}  // namespace
}  // namespace lucid::tools
