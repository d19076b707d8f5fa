// SPDX-License-Identifier: MIT
#include "lucid/common/realtime.hpp"

#include <sched.h>
#include <spdlog/spdlog.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstring>
#include <string>

#include "lucid/common/config_error.hpp"

namespace lucid {

namespace {

/// The process's CPUs before apply_realtime() pinned the loop (for leave_realtime()).
struct Before {
  bool saved = false;
  cpu_set_t cpus{};
};
Before& before() {
  static Before b;
  return b;
}

std::string allowed_cpus(const cpu_set_t& set) {
  std::string out;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &set)) out += (out.empty() ? "" : ", ") + std::to_string(c);
  }
  return out.empty() ? "none" : out;
}

}  // namespace

void add_realtime_options(CLI::App& app, RealtimeOptions& options) {
  app.add_option("--cpu", options.cpu, "pin the loop thread to this CPU (default: any)")
      ->check(CLI::Range(0, CPU_SETSIZE - 1));
  app.add_option("--fifo-priority", options.fifo_priority,
                 "run the loop thread SCHED_FIFO at this priority, 1..99 (needs CAP_SYS_NICE or an rtprio limit; "
                 "refused: a warning, and the normal scheduler)")
      ->check(CLI::Range(1, 99));
  app.add_flag("--lock-memory", options.lock_memory,
               "mlockall: no page faults in the loop (needs CAP_IPC_LOCK or a memlock limit; refused: a warning)");
  app.add_flag("--busy-poll", options.busy_poll, "poll the bus without sleeping (takes one core at 100 %)");
}

std::string apply_realtime(const RealtimeOptions& options) {
  if (options.busy_poll && options.fifo_priority > 0) {
    throw ConfigError("--busy-poll with --fifo-priority " + std::to_string(options.fifo_priority) +
                      ": a SCHED_FIFO loop that never sleeps starves LCM's receive thread (same priority) until "
                      "the kernel's RT throttling steps in; use one of them");
  }
  std::string out;
  const auto add = [&out](const std::string& s) { out += (out.empty() ? "" : ", ") + s; };
  if (options.cpu >= 0) {
    cpu_set_t allowed;
    CPU_ZERO(&allowed);
    if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) {
      throw ConfigError(std::string("--cpu ") + std::to_string(options.cpu) + ": cannot read this process's CPUs (" +
                        std::strerror(errno) + ")");
    }
    if (options.cpu >= CPU_SETSIZE || !CPU_ISSET(options.cpu, &allowed)) {
      throw ConfigError("--cpu " + std::to_string(options.cpu) +
                        ": this process may not run there (allowed: " + allowed_cpus(allowed) + ")");
    }
    before().cpus = allowed;
    before().saved = true;
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(options.cpu, &one);
    if (sched_setaffinity(0, sizeof one, &one) != 0) {
      throw ConfigError("--cpu " + std::to_string(options.cpu) + ": " + std::strerror(errno));
    }
    add("pinned to CPU " + std::to_string(options.cpu));
  }
  if (options.fifo_priority > 0) {
    sched_param p{};
    p.sched_priority = options.fifo_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &p) == 0) {
      add("SCHED_FIFO " + std::to_string(options.fifo_priority));
    } else {
      spdlog::warn(
          "--fifo-priority {}: SCHED_FIFO refused ({}; it needs CAP_SYS_NICE or an rtprio limit of at least {}, "
          "see ulimit -r, and in a container a cgroup with a real-time budget): running on the normal scheduler",
          options.fifo_priority, std::strerror(errno), options.fifo_priority);
      add("SCHED_FIFO refused");
    }
  }
  if (options.lock_memory) {
    rlimit limit{};
    if (geteuid() != 0 && getrlimit(RLIMIT_MEMLOCK, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
      spdlog::warn(
          "--lock-memory: not tried: the memlock limit is {} bytes, and with every future page locked a "
          "later allocation could fail in the loop (raise it: ulimit -l unlimited)",
          static_cast<unsigned long long>(limit.rlim_cur));
      add("mlockall not tried (memlock limit)");
    } else if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      add("memory locked");
    } else {
      spdlog::warn("--lock-memory: mlockall refused ({}): pages may fault in the loop", std::strerror(errno));
      add("mlockall refused");
    }
  }
  if (options.busy_poll) add("busy-polling");
  return out.empty() ? "normal scheduling" : out;
}

void leave_realtime() {
  sched_param p{};
  p.sched_priority = 0;
  (void)sched_setscheduler(0, SCHED_OTHER, &p);  // lowering is always permitted
  if (before().saved) (void)sched_setaffinity(0, sizeof before().cpus, &before().cpus);
}

}  // namespace lucid
