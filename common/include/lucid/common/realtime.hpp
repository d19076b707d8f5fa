// SPDX-License-Identifier: MIT
#pragma once
// Scheduling for a loop process (lucid-node): CPU affinity, SCHED_FIFO, locked memory and
// busy polling, each optional. Their measured effect is in docs/PERFORMANCE.md
// (`scripts/bench loop`). Process setup only: these allocate and may throw.

#include <string>

namespace CLI {
class App;
}

namespace lucid {

struct RealtimeOptions {
  int cpu = -1;              ///< pin the loop thread to this CPU (-1: any)
  int fifo_priority = 0;     ///< SCHED_FIFO at this priority, 1..99 (0: the normal scheduler)
  bool lock_memory = false;  ///< mlockall(MCL_CURRENT | MCL_FUTURE): no page faults in the loop
  bool busy_poll = false;    ///< the loop polls the bus without sleeping (one core at 100 %)
};

/// Adds --cpu, --fifo-priority, --lock-memory and --busy-poll.
void add_realtime_options(CLI::App& app, RealtimeOptions& options);

/// Applies `options` to the calling thread, the loop (threads it starts later inherit them;
/// threads started before keep theirs). A CPU this process may not run on is a ConfigError
/// naming the allowed ones; SCHED_FIFO or mlockall refused by the OS (EPERM: they need
/// CAP_SYS_NICE or an rtprio limit, CAP_IPC_LOCK or a memlock limit) is a warning, and the
/// process runs on without it. Returns what is in effect, in words, for the start-up log.
[[nodiscard]] std::string apply_realtime(const RealtimeOptions& options);

}  // namespace lucid
