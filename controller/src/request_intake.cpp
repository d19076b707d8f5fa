// SPDX-License-Identifier: MIT
#include "request_intake.hpp"

#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>

#include "lucid/controller/setup.hpp"

namespace lucid::controller {

namespace {

using Request = controller_request_t;

void copy_text(char (&dst)[200], const std::string& src) { std::snprintf(dst, sizeof dst, "%s", src.c_str()); }

}  // namespace

RequestIntake::RequestIntake(const SystemConfig& config, const std::string& url, const std::string& channel)
    : config_(config),
      bus_(url),
      limit_(config.controller.request_rate_hz, config.controller.request_burst),
      disarm_limit_(config.controller.request_rate_hz, config.controller.request_burst) {
  if (url.rfind("memq://", 0) == 0) {
    throw ConfigError("--lcm-url '" + url +
                      "': the controller reads requests on an LCM instance of its own, and memq:// does not "
                      "reach across instances (use udpm://)");
  }
  bus_.subscribe<Request>(channel, [this](const Request& r) { on_request(r); });
}

RequestIntake::~RequestIntake() { stop(); }

void RequestIntake::start() {
  thread_ = std::thread([this] { run(); });
}

void RequestIntake::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  drain_outcomes();
}

void RequestIntake::run() {
  while (!stop_.load(std::memory_order_relaxed)) {
    bus_.handle_for(20000);
    drain_outcomes();
    const int64_t now = monotonic_us();
    report_drops(now);
    decode_errors_.store(bus_.decode_errors(), std::memory_order_relaxed);
    bus_.report_errors(now);
  }
}

void RequestIntake::report_drops(int64_t now_us) {
  const int64_t dropped = dropped_.load(std::memory_order_relaxed);
  if (dropped == reported_dropped_ || now_us - last_drop_report_us_ < 1000000) return;
  spdlog::warn("{} requests dropped unread by the rate limit ({} Hz, burst {}) in the last {:.1f} s; {} in all",
               dropped - reported_dropped_, config_.controller.request_rate_hz, config_.controller.request_burst,
               last_drop_report_us_ == 0 ? 0.0 : static_cast<double>(now_us - last_drop_report_us_) * 1e-6, dropped);
  reported_dropped_ = dropped;
  last_drop_report_us_ = now_us;
}

void RequestIntake::on_request(const Request& r) {
  received_.fetch_add(1, std::memory_order_relaxed);
  const int64_t now = monotonic_us();
  RateLimiter& bucket = r.kind == Request::KIND_DISARM ? disarm_limit_ : limit_;
  if (!bucket.allow(now)) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  CheckedRequest c{};
  c.msg = r;
  c.refusal = Refusal::kNone;
  if (r.kind < Request::KIND_ARM || r.kind > Request::KIND_SET_FORCE_TARGET) {
    c.refusal = Refusal::kBadValue;
    copy_text(c.text, "kind = " + std::to_string(static_cast<int>(r.kind)) +
                          ": allowed 1..6 (KIND_ARM..KIND_SET_FORCE_TARGET)");
  } else if (r.session_id == 0) {
    c.refusal = Refusal::kBadValue;
    copy_text(c.text, "session_id = 0: allowed any nonzero id");
  } else if (r.kind == Request::KIND_RUN &&
             (r.mode < static_cast<int8_t>(Mode::kFF) || r.mode > static_cast<int8_t>(Mode::kFull))) {
    c.refusal = Refusal::kBadMode;
    copy_text(c.text, "mode = " + std::to_string(static_cast<int>(r.mode)) + ": allowed 2 (FF), 3 (FF_ACC), 4 (FULL)");
  } else if (r.kind == Request::KIND_SET_GAINS) {
    const Gains<double> g{r.robot_mass_kg, r.kp_acc_kg, r.ki_acc_n_s_per_m, r.kp_force, r.kd_force_s};
    if (running_.load(std::memory_order_relaxed)) {
      c.refusal = Refusal::kRunning;  // before the (costly) analysis
    } else if (const std::string why = gains_range_error(config_, g); !why.empty()) {
      c.refusal = Refusal::kBadValue;
      copy_text(c.text, why);
    } else {
      c.stable_modes = stable_modes(config_, g);
    }
  } else if (r.kind == Request::KIND_SET_FORCE_TARGET && !(std::abs(r.f_des_n) <= config_.actuator.force_limit_n)) {
    char text[200];
    std::snprintf(text, sizeof text, "f_des_n = %.17g: allowed [-%g, %g] N (actuator.force_limit_n)", r.f_des_n,
                  config_.actuator.force_limit_n, config_.actuator.force_limit_n);
    c.refusal = Refusal::kBadValue;
    copy_text(c.text, text);
  }
  if (!checked_.push(c)) dropped_.fetch_add(1, std::memory_order_relaxed);  // the loop is behind: drop
}

void RequestIntake::drain_outcomes() {
  RequestOutcome o{};
  while (outcomes_.pop(o)) {
    if (o.accepted) {
      spdlog::info("request {} (kind {}) from session {}: accepted, now {}", o.request_id, static_cast<int>(o.kind),
                   o.session_id, to_string(o.mode_after));
    } else {
      spdlog::warn("request {} (kind {}) from session {}: refused: {}", o.request_id, static_cast<int>(o.kind),
                   o.session_id, o.text[0] != '\0' ? o.text : to_string(o.refusal));
    }
  }
}

}  // namespace lucid::controller
