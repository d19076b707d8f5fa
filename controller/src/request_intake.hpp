// SPDX-License-Identifier: MIT
#pragma once
// CONTROLLER_REQUEST off the loop's thread (docs/SAFETY.md, "requests"). A thread of its own,
// with an LCM instance of its own, reads every request, drops what exceeds the rate limit
// unread (a flood then costs the loop nothing), checks values against the configuration's
// ranges, runs the stability analysis of SET_GAINS, and hands the result to the loop through a
// lock-free queue. The loop applies a request to the supervisor (cheap), publishes the status
// and hands the outcome back; this thread logs it. The loop never blocks, locks or logs here.

#include <atomic>
#include <cstdint>
#include <lucid/controller_request_t.hpp>
#include <string>
#include <thread>

#include "lucid/common/bus.hpp"
#include "lucid/common/config.hpp"
#include "lucid/common/rate_limiter.hpp"
#include "lucid/common/spsc_queue.hpp"
#include "lucid/controller/supervisor.hpp"

namespace lucid::controller {

/// A request checked by the intake thread, ready for the supervisor.
struct CheckedRequest {
  controller_request_t msg;
  uint32_t stable_modes;  ///< SET_GAINS: the stability verdict of the requested gains
  Refusal refusal;        ///< kNone: give it to the supervisor; else refuse with this
  char text[200];         ///< why, naming the field, the value and what is allowed ("" = the refusal's own text)
};

/// What the loop did with one.
struct RequestOutcome {
  int64_t request_id;
  int64_t session_id;
  int8_t kind;
  bool accepted;
  Refusal refusal;
  Mode mode_after;
  char text[200];
};

class RequestIntake {
 public:
  /// Opens its own LCM instance on `url` (a network URL: memq:// is per instance).
  RequestIntake(const SystemConfig& config, const std::string& url, const std::string& channel);
  RequestIntake(const RequestIntake&) = delete;
  RequestIntake& operator=(const RequestIntake&) = delete;
  ~RequestIntake();

  void start();
  void stop();

  // Loop thread:
  [[nodiscard]] bool pop(CheckedRequest& out) { return checked_.pop(out); }
  void done(const RequestOutcome& o) {
    if (!outcomes_.push(o)) outcomes_lost_.fetch_add(1, std::memory_order_relaxed);
  }
  /// The loop's mode, for the cheap refusals made here (gains while running).
  void set_running(bool running) { running_.store(running, std::memory_order_relaxed); }

  [[nodiscard]] int64_t received() const { return received_.load(std::memory_order_relaxed); }
  [[nodiscard]] int64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  [[nodiscard]] int64_t decode_errors() const { return decode_errors_.load(std::memory_order_relaxed); }

 private:
  void run();
  void on_request(const controller_request_t& r);
  void drain_outcomes();
  void report_drops(int64_t now_us);

  SystemConfig config_;
  Bus bus_;
  SpscQueue<CheckedRequest, 64> checked_;
  SpscQueue<RequestOutcome, 64> outcomes_;
  RateLimiter limit_;
  RateLimiter disarm_limit_;  ///< a budget of its own: a flood of other kinds cannot starve a disarm
  std::atomic<bool> running_{false};
  std::atomic<bool> stop_{false};
  std::atomic<int64_t> received_{0};
  std::atomic<int64_t> dropped_{0};
  std::atomic<int64_t> decode_errors_{0};
  std::atomic<int64_t> outcomes_lost_{0};
  int64_t reported_dropped_ = 0;
  int64_t last_drop_report_us_ = 0;
  std::thread thread_;
};

}  // namespace lucid::controller
