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
  bool lock_memory = false;  ///< mlockall(MCL_CURRENT | MCL_FUTURE), the whole process: no paging
  bool busy_poll = false;    ///< the loop polls the bus without sleeping (one core at 100 %)
};

/// Adds --cpu, --fifo-priority, --lock-memory and --busy-poll.
void add_realtime_options(CLI::App& app, RealtimeOptions& options);

/// Applies `options` to the calling thread, the loop (threads it starts later inherit them, LCM's
/// receive thread among them, which LCM starts at the first subscription; threads started before
/// keep theirs). Errors (ConfigError): a CPU this process may not run on (naming the allowed
/// ones); --busy-poll with --fifo-priority (a SCHED_FIFO loop that never sleeps starves LCM's
/// receive thread, which shares its priority, until the kernel's RT throttling steps in).
/// Warnings, and the process runs on without it: SCHED_FIFO refused (EPERM: it needs
/// CAP_SYS_NICE or an rtprio limit); mlockall refused, or not tried under a finite memlock limit
/// without root (with MCL_FUTURE a later allocation could then fail in the loop). Returns what is
/// in effect, in words, for the start-up log.
[[nodiscard]] std::string apply_realtime(const RealtimeOptions& options);

/// Gives the calling thread the normal scheduler and every CPU the process had before
/// apply_realtime() (nothing if it was not called): for a thread the loop starts that must not
/// compete with it (the controller's request intake under a request flood).
void leave_realtime();

}  // namespace lucid
