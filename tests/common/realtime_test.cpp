// SPDX-License-Identifier: MIT
// apply_realtime: a CPU outside the process's set is an error naming the allowed ones; a valid
// one pins the thread; SCHED_FIFO is either in effect or reported refused, never claimed
// falsely, and never with busy polling; leave_realtime undoes both. Each test restores the
// thread's scheduling.
#include "lucid/common/realtime.hpp"

#include <gtest/gtest.h>
#include <sched.h>

#include <CLI/CLI.hpp>
#include <string>

#include "lucid/common/config_error.hpp"

namespace lucid {
namespace {

struct RestoreScheduling {
  RestoreScheduling() {
    CPU_ZERO(&cpus);
    EXPECT_EQ(sched_getaffinity(0, sizeof cpus, &cpus), 0);
    policy = sched_getscheduler(0);
    EXPECT_EQ(sched_getparam(0, &param), 0);
  }
  ~RestoreScheduling() {
    sched_setaffinity(0, sizeof cpus, &cpus);
    sched_setscheduler(0, policy, &param);
  }
  cpu_set_t cpus{};
  int policy = SCHED_OTHER;
  sched_param param{};
};

int first_allowed_cpu(const cpu_set_t& set) {
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &set)) return c;
  }
  return -1;
}

TEST(Realtime, NothingAskedIsNormalScheduling) { EXPECT_EQ(apply_realtime({}), "normal scheduling"); }

TEST(Realtime, ACpuOutsideTheProcesssSetIsRefusedNamingTheAllowedOnes) {
  RestoreScheduling restore;
  RealtimeOptions o;
  o.cpu = CPU_SETSIZE - 1;  // no VM here has 1024 CPUs
  try {
    (void)apply_realtime(o);
    FAIL() << "CPU " << o.cpu << " accepted";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("--cpu 1023: this process may not run there (allowed: "), std::string::npos) << what;
    EXPECT_NE(what.find(std::to_string(first_allowed_cpu(restore.cpus))), std::string::npos) << what;
  }
}

TEST(Realtime, AnAllowedCpuPinsTheThread) {
  RestoreScheduling restore;
  RealtimeOptions o;
  o.cpu = first_allowed_cpu(restore.cpus);
  ASSERT_GE(o.cpu, 0);
  EXPECT_EQ(apply_realtime(o), "pinned to CPU " + std::to_string(o.cpu));
  cpu_set_t now;
  CPU_ZERO(&now);
  ASSERT_EQ(sched_getaffinity(0, sizeof now, &now), 0);
  EXPECT_EQ(CPU_COUNT(&now), 1);
  EXPECT_TRUE(CPU_ISSET(o.cpu, &now));
}

TEST(Realtime, FifoIsInEffectOrReportedRefused) {
  RestoreScheduling restore;
  RealtimeOptions o;
  o.fifo_priority = 10;
  const std::string text = apply_realtime(o);
  if (sched_getscheduler(0) == SCHED_FIFO) {
    EXPECT_EQ(text, "SCHED_FIFO 10");
    sched_param p{};
    ASSERT_EQ(sched_getparam(0, &p), 0);
    EXPECT_EQ(p.sched_priority, 10);
  } else {
    EXPECT_EQ(text, "SCHED_FIFO refused");
  }
}

TEST(Realtime, BusyPollingAtFifoPriorityIsRefusedSayingWhy) {
  RestoreScheduling restore;
  RealtimeOptions o;
  o.fifo_priority = 10;
  o.busy_poll = true;
  try {
    (void)apply_realtime(o);
    FAIL() << "busy-poll with SCHED_FIFO accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("--busy-poll with --fifo-priority 10: a SCHED_FIFO loop that never sleeps "
                                         "starves LCM's receive thread"),
              std::string::npos)
        << e.what();
  }
  EXPECT_NE(sched_getscheduler(0), SCHED_FIFO) << "refused, yet applied";
}

TEST(Realtime, LeavingGivesTheThreadBackTheNormalSchedulerAndEveryCpu) {
  RestoreScheduling restore;
  RealtimeOptions o;
  o.cpu = first_allowed_cpu(restore.cpus);
  o.fifo_priority = 10;
  (void)apply_realtime(o);
  leave_realtime();
  EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);
  cpu_set_t now;
  CPU_ZERO(&now);
  ASSERT_EQ(sched_getaffinity(0, sizeof now, &now), 0);
  EXPECT_TRUE(CPU_EQUAL(&now, &restore.cpus)) << CPU_COUNT(&now) << " CPUs, before " << CPU_COUNT(&restore.cpus);
}

TEST(Realtime, TheOptionsCheckTheirRanges) {
  for (const char* bad : {"--fifo-priority=0", "--fifo-priority=100", "--cpu=-1"}) {
    CLI::App app;
    RealtimeOptions o;
    add_realtime_options(app, o);
    const char* argv[] = {"test", bad};
    EXPECT_THROW(app.parse(2, argv), CLI::ValidationError) << bad;
  }
  CLI::App app;
  RealtimeOptions o;
  add_realtime_options(app, o);
  const char* argv[] = {"test", "--cpu", "0", "--fifo-priority", "50", "--lock-memory", "--busy-poll"};
  app.parse(7, argv);
  EXPECT_EQ(o.cpu, 0);
  EXPECT_EQ(o.fifo_priority, 50);
  EXPECT_TRUE(o.lock_memory);
  EXPECT_TRUE(o.busy_poll);
}

}  // namespace
}  // namespace lucid
