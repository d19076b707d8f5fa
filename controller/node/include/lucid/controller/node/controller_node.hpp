// SPDX-License-Identifier: MIT
#pragma once
// lucid-controller as a node on a lucid::Bus: the supervisor around the transparency law.
// Answers every sensor sample with one actuator_cmd_t on COMMAND, paired with its estimate by
// EstimatePairing (or without it: the supervisor then degrades or stops). Requests come checked
// from a RequestIntake (its own thread and bus). Publishes controller_status_t on
// CONTROLLER_STATUS at status_rate_hz, on every mode change and after every request. Every
// input is checked as docs/SAFETY.md says: one sample stream and one estimator followed, no
// future seq, plausible values, a sample timeout.

#include <cstdint>
#include <functional>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/controller_request_t.hpp>
#include <lucid/controller_status_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <memory>
#include <string>

#include "lucid/common/bus.hpp"
#include "lucid/common/histogram.hpp"
#include "lucid/config/config.hpp"
#include "lucid/controller/command_message.hpp"
#include "lucid/controller/node/estimate_pairing.hpp"
#include "lucid/controller/node/request_intake.hpp"
#include "lucid/controller/supervisor.hpp"
#include "lucid/core/sample_lateness.hpp"
#include "lucid/core/stream_guard.hpp"

namespace lucid::controller {

class ControllerNode {
 public:
  /// Checked requests applied per poll (the rest wait for the next one, 5 ms at most).
  static constexpr int kRequestsPerPoll = 2;

  ControllerNode(const SystemConfig& config, Bus& bus, const Channels& channels, RequestIntake& intake);

  /// The longest a round waits for traffic: checked requests and the sample timeout need the loop.
  static constexpr int64_t kMaxWaitUs = 5000;

  /// One round of the process loop: due answers, requests, the sample timeout, the status,
  /// then traffic for up to `max_wait_us` (at most kMaxWaitUs; 0: poll without waiting, for a
  /// busy-polling loop). Runs until `stop()` (the process then stops the intake and publishes
  /// the final status).
  void run(const std::function<bool()>& stop);
  void spin_once(int64_t max_wait_us = kMaxWaitUs);

  /// Answers a sample whose estimate did not come in time, applies checked requests and
  /// watches the sample stream for silence.
  void poll();
  void publish_status();

  [[nodiscard]] uint32_t stable_modes() const { return supervisor_config_.stable_modes; }
  [[nodiscard]] int64_t source_id() const { return source_id_; }
  [[nodiscard]] bool running() const { return is_running(supervisor_->mode()); }
  [[nodiscard]] Mode mode() const { return supervisor_->mode(); }
  [[nodiscard]] std::string summary_json() const;
  void log_summary() const;

 private:
  void restart_stream();
  [[nodiscard]] bool conflict_recent(int64_t now_us) const;
  void on_sample(const sensor_sample_t& s);
  void on_estimate(const estimate_t& e);
  void answer_due();
  void answer(const EstimatePairing::StoredSample& stored, int64_t arrival_us);
  void apply_request(const CheckedRequest& c);
  void note_transition(Mode from, Mode to, bool degraded, Reason why);
  void republish();
  [[nodiscard]] int64_t wait_budget_us(int64_t limit_us) const;
  [[nodiscard]] int64_t conflicts() const;
  [[nodiscard]] int64_t refused_samples() const;

  SystemConfig config_;
  Bus& bus_;
  Channels channels_;
  RequestIntake& intake_;
  SupervisorConfig<double> supervisor_config_;
  std::unique_ptr<Supervisor<double>> supervisor_;
  bool use_estimate_signals_;
  int64_t period_us_;
  int64_t stream_timeout_us_;
  int64_t sample_timeout_us_;
  int64_t status_period_us_;
  StreamGuard stream_;
  SampleLateness lateness_;  ///< of the followed stream's samples (controller.max_sample_age_s)
  /// This host's timeline for the latency statistics: the monotonic clock put on the wall clock's
  /// epoch once, at start, as the plant simulator stamps sample_utime, so a wall-clock step after
  /// both started moves neither side. The bridge's timeline is the board's clock, put on the wall
  /// clock's epoch at each link session: its latencies drift with the board's crystal.
  int64_t timeline_offset_us_;
  int64_t source_id_;
  Plausibility plausibility_;
  EstimatePairing pairing_;
  int64_t sample_conflicts_ = 0;
  int64_t last_sample_conflict_us_ = 0;
  int64_t rejected_samples_ = 0;
  int64_t rejected_estimates_ = 0;
  int64_t drive_timeouts_ = 0;
  int64_t safe_stops_ = 0;  ///< times the safe stop began (not ticks in it)
  bool in_safe_stop_ = false;
  bool sample_lost_ = false;
  int64_t last_poll_us_ = 0;
  int64_t awake_since_us_ = 0;
  int64_t last_answer_us_ = 0;
  int64_t next_status_us_ = 0;
  bool answered_ = false;
  bool status_due_ = false;
  actuator_cmd_t last_cmd_{};
  int64_t commands_ = 0;
  int64_t saturated_ = 0;
  int64_t no_estimate_ = 0;
  int64_t degraded_ticks_ = 0;
  int64_t fault_ticks_ = 0;
  int64_t transitions_ = 0;
  Reason last_reason_ = Reason::kNone;
  std::string transition_text_;
  controller_request_t last_request_{};
  bool last_accepted_ = false;
  Refusal last_refusal_ = Refusal::kNone;
  std::string last_refusal_text_;
  MicrosHistogram compute_us_;
  MicrosHistogram latency_us_;
};

}  // namespace lucid::controller
