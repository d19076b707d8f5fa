// SPDX-License-Identifier: MIT
#include "lucid/controller/node/request_intake.hpp"

#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>

#include "lucid/common/realtime.hpp"
#include "lucid/controller/auth_refusal.hpp"
#include "lucid/controller/setup.hpp"

namespace lucid::controller {

namespace {

using Request = controller_request_t;

void copy_text(char (&dst)[200], const std::string& src) { std::snprintf(dst, sizeof dst, "%s", src.c_str()); }

}  // namespace

std::unique_ptr<Bus> request_bus(const std::string& url) {
  if (url.rfind("memq://", 0) == 0) {
    throw ConfigError("--lcm-url '" + url +
                      "': the controller reads requests on an LCM instance of its own, and memq:// does not "
                      "reach across instances (use udpm://)");
  }
  return std::make_unique<LcmBus>(url);
}

std::string modes_text(uint32_t mask) {
  std::string out;
  for (const auto m : {Mode::kFF, Mode::kFFAcc, Mode::kFull}) {
    if (mask & mode_bit(m)) out += std::string(out.empty() ? "" : ", ") + to_string(m);
  }
  return out.empty() ? "none" : out;
}

RequestIntake::RequestIntake(const SystemConfig& config, std::unique_ptr<Bus> bus, const std::string& channel,
                             std::optional<AuthKey> key)
    : config_(config),
      bus_(std::move(bus)),
      channel_(channel),
      auth_(key, config.controller.require_auth, static_cast<int64_t>(config.controller.request_max_age_s * 1e6),
            bus_->wall_us()),
      limit_(config.controller.request_rate_hz, config.controller.request_burst),
      refusal_limit_(config.controller.request_rate_hz, config.controller.request_burst),
      analysis_limit_(kAnalysesPerS, kAnalysesPerS) {
  bus_->subscribe<Request>(channel, [this](const Request& r) { on_request(r); });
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
  // Never at the loop's real-time priority or on its CPU: a request flood must not compete with it.
  leave_realtime();
  while (!stop_.load(std::memory_order_relaxed)) step(20000);
}

void RequestIntake::step(int64_t timeout_us) {
  bus_->handle_for(timeout_us);
  drain_outcomes();
  const int64_t now = bus_->now_us();
  report_drops(now);
  decode_errors_.store(bus_->decode_errors(), std::memory_order_relaxed);
  bus_->report_errors(now);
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
  const int64_t now = bus_->now_us();
  const int64_t wall = bus_->wall_us();
  // Authenticated first: the disarm's own queue must not be open to a forged session id. A MAC
  // costs this thread, never the loop.
  const AuthVerdict verdict = auth_.check(channel_, r, wall);
  unauthenticated_.store(auth_.unauthenticated(), std::memory_order_relaxed);
  replayed_.store(auth_.replayed(), std::memory_order_relaxed);
  stale_.store(auth_.stale(), std::memory_order_relaxed);
  const int64_t owner = owner_.load(std::memory_order_relaxed);
  if (verdict == AuthVerdict::kOk && r.kind == Request::KIND_DISARM && r.session_id != 0 &&
      (owner == 0 || r.session_id == owner)) {
    CheckedRequest d{};
    d.msg = r;
    d.refusal = Refusal::kNone;
    // Full: 8 disarms are already pending, and the loop applies the newest of them.
    if (!disarms_.push(d)) dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  // Refusals of unauthenticated requests have a budget of their own: a stranger's flood does not
  // use up the operators' requests.
  if (!(verdict == AuthVerdict::kOk ? limit_ : refusal_limit_).allow(now)) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  CheckedRequest c{};
  c.msg = r;
  c.refusal = Refusal::kNone;
  if (verdict != AuthVerdict::kOk) {
    c.refusal = refusal_of(verdict);
    copy_text(c.text, auth_.explain(verdict, r.session_id, r.utime, r.auth_counter, wall));
    // Not the session it claims: the answer names none, so a forged copy of an operator's
    // pending request cannot pass for the answer to it.
    if (is_unauthenticated(verdict)) c.msg.session_id = 0;
  } else if (r.kind < Request::KIND_ARM || r.kind > Request::KIND_SET_FORCE_TARGET) {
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
    } else if (have_analysed_ && same_gains(g, analysed_)) {
      c.stable_modes = analysed_modes_;  // the same gains again: the same verdict, no analysis
    } else if (!analysis_limit_.allow(now)) {
      // The stability analysis takes tens of ms of a core: its own, tighter budget.
      c.refusal = Refusal::kRateLimited;
      copy_text(c.text, "stability analyses are limited to " + std::to_string(kAnalysesPerS) +
                            " per second: send these gains again later");
    } else {
      c.stable_modes = stable_modes(config_, g);
      analysed_ = g;
      analysed_modes_ = c.stable_modes;
      have_analysed_ = true;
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

bool RequestIntake::same_gains(const Gains<double>& a, const Gains<double>& b) {
  return a.robot_mass_kg == b.robot_mass_kg && a.kp_acc_kg == b.kp_acc_kg && a.ki_acc_n_s_per_m == b.ki_acc_n_s_per_m &&
         a.kp_force == b.kp_force && a.kd_force_s == b.kd_force_s;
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
