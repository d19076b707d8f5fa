// SPDX-License-Identifier: MIT
#pragma once
// CONTROLLER_REQUEST off the loop's thread (docs/SAFETY.md, "requests"). A thread of its own,
// with an LCM instance of its own, reads every request, authenticates it (RequestAuthenticator:
// MAC, freshness, counter; a refusal is counted and, within the rate limit, answered with its
// reason), drops what exceeds the rate limit
// unread (a flood then costs the loop little), checks values against the configuration's
// ranges, runs the stability analysis of SET_GAINS, and hands the result to the loop through a
// lock-free queue. A disarm from the owner (or while nobody owns the controller) is never
// rate-limited: it has a queue of its own, and the loop applies the newest one first. The loop
// applies a request to the supervisor (a few comparisons), publishes the status and hands the
// outcome back; this thread logs it. The loop neither blocks nor waits on this thread.

#include <atomic>
#include <cstdint>
#include <lucid/controller_request_t.hpp>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "lucid/common/bus.hpp"
#include "lucid/common/request_auth.hpp"
#include "lucid/common/spsc_queue.hpp"
#include "lucid/config/config.hpp"
#include "lucid/controller/supervisor.hpp"
#include "lucid/core/rate_limiter.hpp"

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

/// The intake's own bus: a second LcmBus on `url`. Throws ConfigError for memq://, which does
/// not reach across LCM instances.
[[nodiscard]] std::unique_ptr<Bus> request_bus(const std::string& url);

/// "FF, FF_ACC, FULL" for a mask of Mode bits ("none" when empty).
[[nodiscard]] std::string modes_text(uint32_t mask);

class RequestIntake {
 public:
  /// Reads `channel` on `bus`, a bus of its own (the process gives it a second LcmBus on the
  /// same network URL; tests a FakeBus). Without start(), step() runs it on the caller's thread.
  /// `key`: the operators' key; without one every request is refused while
  /// controller.require_auth is true.
  RequestIntake(const SystemConfig& config, std::unique_ptr<Bus> bus, const std::string& channel,
                std::optional<AuthKey> key = std::nullopt);
  RequestIntake(const RequestIntake&) = delete;
  RequestIntake& operator=(const RequestIntake&) = delete;
  ~RequestIntake();

  void start();
  void stop();
  /// One round of the intake thread: waits up to `timeout_us` for requests and checks them.
  void step(int64_t timeout_us);

  // Loop thread:
  /// The next request: the newest pending owner's disarm first (older ones are coalesced).
  [[nodiscard]] bool pop(CheckedRequest& out) {
    bool any = false;
    while (disarms_.pop(out)) any = true;
    return any || checked_.pop(out);
  }
  void done(const RequestOutcome& o) {
    if (!outcomes_.push(o)) outcomes_lost_.fetch_add(1, std::memory_order_relaxed);
  }
  /// The loop's mode, for the cheap refusals made here (gains while running).
  void set_running(bool running) { running_.store(running, std::memory_order_relaxed); }
  /// The session that owns the controller (0: none), for the disarm budget.
  void set_owner(int64_t session) { owner_.store(session, std::memory_order_relaxed); }

  [[nodiscard]] int64_t received() const { return received_.load(std::memory_order_relaxed); }
  [[nodiscard]] int64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  [[nodiscard]] int64_t decode_errors() const { return decode_errors_.load(std::memory_order_relaxed); }
  /// Requests refused by the authentication, by kind (RequestAuthenticator's counters).
  [[nodiscard]] int64_t unauthenticated() const { return unauthenticated_.load(std::memory_order_relaxed); }
  [[nodiscard]] int64_t replayed() const { return replayed_.load(std::memory_order_relaxed); }
  [[nodiscard]] int64_t stale() const { return stale_.load(std::memory_order_relaxed); }
  [[nodiscard]] bool has_key() const { return auth_.has_key(); }

 private:
  void run();
  void on_request(const controller_request_t& r);
  void drain_outcomes();
  void report_drops(int64_t now_us);

  SystemConfig config_;
  std::unique_ptr<Bus> bus_;
  std::string channel_;
  RequestAuthenticator auth_;
  SpscQueue<CheckedRequest, 64> checked_;
  SpscQueue<CheckedRequest, 8> disarms_;  ///< the owner's disarms: never rate-limited
  SpscQueue<RequestOutcome, 64> outcomes_;
  static constexpr int kAnalysesPerS = 2;  ///< stability analyses per second (each takes tens of ms)
  [[nodiscard]] static bool same_gains(const Gains<double>& a, const Gains<double>& b);

  RateLimiter limit_;
  RateLimiter refusal_limit_;  ///< answers to requests that fail authentication
  RateLimiter analysis_limit_;
  Gains<double> analysed_{};  ///< the last gains analysed, and their verdict
  uint32_t analysed_modes_ = 0U;
  bool have_analysed_ = false;
  std::atomic<bool> running_{false};
  std::atomic<int64_t> owner_{0};
  std::atomic<bool> stop_{false};
  std::atomic<int64_t> received_{0};
  std::atomic<int64_t> dropped_{0};
  std::atomic<int64_t> decode_errors_{0};
  std::atomic<int64_t> outcomes_lost_{0};
  std::atomic<int64_t> unauthenticated_{0};
  std::atomic<int64_t> replayed_{0};
  std::atomic<int64_t> stale_{0};
  int64_t reported_dropped_ = 0;
  int64_t last_drop_report_us_ = 0;
  std::thread thread_;
};

}  // namespace lucid::controller
