// SPDX-License-Identifier: MIT
// The studies' one parallel runner: every task once, errors kept per task, a stop honoured.
#include "lucid/tools/parallel.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

namespace lucid::tools {
namespace {

TEST(RunParallel, RunsEveryTaskOnceAndKeepsEachTasksError) {
  std::vector<std::atomic<int>> runs(100);
  const auto errors = run_parallel(runs.size(), 3, [&](std::size_t i) {
    ++runs[i];
    if (i % 10 == 7) throw std::runtime_error("task " + std::to_string(i) + " failed");
  });
  ASSERT_EQ(errors.size(), 100U);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    EXPECT_EQ(runs[i].load(), 1) << i;
    EXPECT_EQ(errors[i], i % 10 == 7 ? "task " + std::to_string(i) + " failed" : "") << i;
  }
}

TEST(RunParallel, AStopEndsTheHandingOutOfTasks) {
  std::atomic<int> started{0};
  std::atomic<bool> stop{false};
  (void)run_parallel(
      1000, 1,
      [&](std::size_t i) {
        ++started;
        if (i == 4) stop = true;
      },
      [&] { return stop.load(); });
  EXPECT_EQ(started.load(), 5);  // one thread: tasks 0..4, then the stop
}

TEST(RunParallel, MoreThreadsThanTasksAndNoTasksAreFine) {
  std::atomic<int> n{0};
  EXPECT_EQ(run_parallel(2, 64, [&](std::size_t) { ++n; }).size(), 2U);
  EXPECT_EQ(n.load(), 2);
  EXPECT_TRUE(run_parallel(0, 4, [&](std::size_t) { ++n; }).empty());
  EXPECT_EQ(n.load(), 2);
}

}  // namespace
}  // namespace lucid::tools
