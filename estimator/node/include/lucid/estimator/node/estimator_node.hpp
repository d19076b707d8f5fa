// SPDX-License-Identifier: MIT
#pragma once
// lucid-estimator as a node on a lucid::Bus: SENSOR in, one estimate_t per sample on ESTIMATE
// (EstimateStream decides what to answer). Warns when the followed stream falls silent and, at
// most once a second, about refused samples. Requests (a tare) on ESTIMATOR_REQUEST, answered
// on ESTIMATOR_STATUS; a request is taken only if it is authenticated (RequestAuthenticator:
// its MAC, its utime within controller.request_max_age_s of this clock and after this node
// started, its auth_counter above the session's last), new (its request_id above the session's last), sane,
// within the request rate, and while CONTROLLER_STATUS says the controller exerts no force (heard
// within the last second, and no running mode heard in it); a controller that starts running
// cancels a running tare. Tests run it on a FakeBus.

#include <cstdint>
#include <functional>
#include <lucid/controller_status_t.hpp>
#include <lucid/estimator_request_t.hpp>
#include <lucid/estimator_status_t.hpp>
#include <map>
#include <optional>
#include <string>

#include "lucid/common/bus.hpp"
#include "lucid/common/request_auth.hpp"
#include "lucid/config/config.hpp"
#include "lucid/core/rate_limiter.hpp"
#include "lucid/estimator/node/estimate_stream.hpp"

namespace lucid::estimator {

class EstimatorNode {
 public:
  /// A stream silent this long is reported as dead, us.
  static constexpr int64_t kSilentAfterUs = 100000;
  /// The controller is seen disarmed when its CONTROLLER_STATUS was heard within this, us.
  static constexpr int64_t kRequestClockToleranceUs = 1000000;
  /// The shortest and longest tare a request may ask for, s.
  static constexpr double kMinTareS = 0.1;
  static constexpr double kMaxTareS = 10.0;
  /// Sessions whose last request_id is remembered; beyond, those older than the clock tolerance
  /// are forgotten (their requests fail the clock check anyway), else a new session is refused.
  static constexpr std::size_t kMaxSessions = 64;
  /// Authenticated requests handled per second, sustained and in a burst, and as many refusals
  /// of unauthenticated ones; more are dropped unanswered (counted).
  static constexpr double kRequestRateHz = 5.0;
  static constexpr double kRequestBurst = 5.0;
  /// Requests looked at (their MAC computed) per second at most, on the sample thread.
  static constexpr double kRequestCapHz = 50.0;
  static constexpr double kRequestCapBurst = 20.0;

  /// `key`: the operators' key; without one every request is refused while
  /// controller.require_auth is true.
  EstimatorNode(const SystemConfig& config, Bus& bus, const Channels& channels,
                const std::optional<AuthKey>& key = std::nullopt);

  /// Handles traffic for up to `timeout_us`, then reports. The process calls it until stopped.
  void spin_once(int64_t timeout_us);
  /// The reports alone (a silent stream, refused samples, decode errors), for a loop that
  /// handles the bus itself (lucid-node).
  void report_now();
  /// Runs until `stop()` is true.
  void run(const std::function<bool()>& stop);

  [[nodiscard]] const EstimateStream& estimates() const { return stream_; }
  [[nodiscard]] int64_t source_id() const { return source_id_; }
  [[nodiscard]] bool reported_silent() const { return reported_silent_; }
  /// The last estimator_status_t published (what a request got).
  [[nodiscard]] const estimator_status_t& status() const { return status_; }
  /// Requests dropped by the rate limit.
  [[nodiscard]] int64_t requests_dropped() const {
    return request_cap_.refused() + refusal_limit_.refused() + request_limit_.refused();
  }
  /// One line with the node's counters (logged at exit).
  [[nodiscard]] std::string summary() const;

 private:
  void on_sample(const sensor_sample_t& s);
  void on_request(const estimator_request_t& r);
  void on_controller_status(const controller_status_t& s);
  void end_of_tare();
  void publish_status(const estimator_request_t& r, bool accepted, const std::string& reason);
  void report(int64_t now_us);

  Bus& bus_;
  Channels channels_;
  int64_t source_id_;
  EstimateStream stream_;
  int64_t last_report_us_ = 0;
  int64_t reported_refused_ = 0;
  bool reported_silent_ = false;
  double loop_rate_hz_;
  RequestAuthenticator auth_;
  struct SessionRecord {
    int64_t request_id;
    int64_t utime;
  };
  std::map<int64_t, SessionRecord> sessions_;  ///< per session; requests are rare: not the sample path
  RateLimiter request_cap_{kRequestCapHz, kRequestCapBurst};
  RateLimiter refusal_limit_{kRequestRateHz, kRequestBurst};
  RateLimiter request_limit_{kRequestRateHz, kRequestBurst};
  int64_t reported_dropped_ = 0;
  int64_t controller_heard_us_ = -1;    ///< bus time of the last CONTROLLER_STATUS (-1: none)
  int64_t controller_running_us_ = -1;  ///< ... of the last one in a running mode
  estimator_request_t tare_request_{};  ///< the request of the running (or last) tare
  std::string tare_reason_;             ///< what it did, in words (answered again to a re-send)
  estimator_status_t status_{};
};

}  // namespace lucid::estimator
