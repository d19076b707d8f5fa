// SPDX-License-Identifier: MIT
#pragma once
// The controller supervisor: an explicit state machine around the control law, pure (no heap,
// no exceptions, no I/O, no clock; templated on scalar so it also builds for the MCU).
//
//   DISABLED --arm--> ARMED --run(mode)--> RUNNING{FF, FF_ACC, FULL} --disarm--> DISABLED
//       any --(NaN or absurd input, stale sample, seq gap, sample loss, a second publisher,
//              estimate loss with stop)--> FAULT (latched)
//   FAULT --reset--> DISABLED
//
// Every tick: step(TickInput) -> TickOutput (command + mode + the reason of a transition, set
// only on the tick it happens so callers log it once). Requests: request(RequestIn) ->
// RequestOut (accepted, or the refusal reason); the state changes only through these two.
//
// Bumpless: each term of the law has a weight in [0, 1] that moves towards its mode's target
// at 1/mode_ramp_s, so arming, mode changes and disarming never step the force. A fault
// ramps the last command linearly to zero within fault_ramp_s, whatever the inputs; a
// non-finite input gives zero force at once. A lost or diverged estimate either drops the
// force feedback (held, faded out; FF+acc continue on the raw sensors: "degraded") or stops,
// by config. Leaving a fault takes a request; leaving the degraded state takes a request, or
// (recover_ticks > 0) that many ticks of a healthy estimate, after which the force feedback
// fades back in. When the drive reports that it applied zero for want of a command (its
// watchdog), every term restarts from zero and fades back in: a stalled controller never
// resumes with a step.

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "lucid/controller/control_law.hpp"
#include "lucid/core/sensor_bits.hpp"

namespace lucid::controller {

/// Values equal actuator_cmd_t.MODE_* (checked where the message is built).
enum class Mode : int8_t { kDisabled = 0, kArmed = 1, kFF = 2, kFFAcc = 3, kFull = 4, kFault = 5 };

[[nodiscard]] constexpr bool is_running(Mode m) { return m == Mode::kFF || m == Mode::kFFAcc || m == Mode::kFull; }

/// Bit of a mode in a stable-modes mask.
[[nodiscard]] constexpr uint32_t mode_bit(Mode m) { return 1U << static_cast<uint32_t>(m); }

/// Arming needs the gains stable in both modes that use them.
constexpr uint32_t kArmNeedsStable = mode_bit(Mode::kFFAcc) | mode_bit(Mode::kFull);

/// What the caller knows of the estimate answering this tick.
enum class EstimateHealth : uint8_t {
  kOk = 0,
  kStale,        ///< none for this sample, or older than allowed
  kDiverged,     ///< the estimator reported divergence, a reset or no initialisation
  kImplausible,  ///< absurd values, a rate no strap can produce, or not the estimate of this sample
};

enum class OnEstimateLoss : uint8_t { kDegrade = 0, kStop };

/// The estimate's health from its status bits (lucid::estimate_status) and its age: a diverged
/// or uninitialised filter is kDiverged; one more than `max_age_ticks` behind (or none: age < 0)
/// is kStale. A rejected or gated measurement still leaves a valid prediction: kOk.
[[nodiscard]] constexpr EstimateHealth estimate_health(uint32_t status, int64_t age_ticks, int64_t max_age_ticks) {
  if (age_ticks < 0 || age_ticks > max_age_ticks) return EstimateHealth::kStale;
  if (status & (estimate_status::kDiverged | estimate_status::kNotInitialised)) return EstimateHealth::kDiverged;
  return EstimateHealth::kOk;
}

/// Latched fault bits (equal controller_status_t.FAULT_*).
namespace fault {
constexpr uint32_t kNanInput = 1U;
constexpr uint32_t kEstimate = 2U;  ///< estimate lost or diverged with on_estimate_loss = stop
constexpr uint32_t kSampleStale = 4U;
constexpr uint32_t kSeqGap = 8U;
constexpr uint32_t kSampleLost = 16U;      ///< no sensor sample for the sample timeout
constexpr uint32_t kStreamConflict = 32U;  ///< a second publisher of samples or estimates
constexpr uint32_t kHostLost = 64U;        ///< the host's heartbeat stopped (the interface board's watchdog)
}  // namespace fault

/// Why the mode (or the degraded flag) changed.
enum class Reason : uint8_t {
  kNone = 0,
  kRequest,              ///< an accepted request
  kAutostart,            ///< config autostart, inputs healthy
  kNanInput,             ///< a non-finite input: zero force at once
  kSampleStale,          ///< the sensor sample arrived later than max_sample_age_s
  kSeqGap,               ///< more sensor samples were missing than max_seq_gap
  kEstimateStale,        ///< no estimate within the allowed age
  kEstimateDiverged,     ///< the estimator reported divergence
  kSampleLost,           ///< no sensor sample within the sample timeout
  kStreamConflict,       ///< a second publisher of samples or estimates
  kEstimateImplausible,  ///< the estimate failed the plausibility checks
  kRecovered,            ///< the estimate was healthy for recover_ticks: force feedback fades back in
  kHostLost,             ///< no heartbeat from the supervising host within its timeout
};

/// Why a request was refused.
enum class Refusal : uint8_t {
  kNone = 0,
  kFaultLatched,       ///< in FAULT: reset first
  kNotFaulted,         ///< reset requested without a fault
  kNotArmed,           ///< run requested while disabled: arm first
  kAlreadyArmed,       ///< arm requested while armed or running
  kUnstableGains,      ///< the gains fail the closed-loop stability check
  kNoSample,           ///< no sensor sample yet
  kSampleStale,        ///< the last sensor sample was stale, had a seq gap or a NaN
  kEstimateUnhealthy,  ///< the mode needs the estimate and it is stale or diverged
  kSessionBusy,        ///< another session owns the controller
  kBadMode,            ///< run needs FF, FF_ACC or FULL
  kBadValue,           ///< a non-finite or out-of-range value, or session id 0
  kRunning,            ///< gains change only when not running
  kRateLimited,        ///< too many requests: dropped unread (the caller's refusal)
  kStreamConflict,     ///< a second publisher of samples or estimates was heard recently
  kUnauthenticated,    ///< no key held, unsigned, or a MAC that does not verify (the intake's refusal)
  kReplayed,           ///< auth_counter not above the session's last (the intake's refusal)
  kStale,              ///< utime too far from the receiver's clock (the intake's refusal)
};

[[nodiscard]] constexpr const char* to_string(Mode m) {
  switch (m) {
    case Mode::kDisabled:
      return "DISABLED";
    case Mode::kArmed:
      return "ARMED";
    case Mode::kFF:
      return "FF";
    case Mode::kFFAcc:
      return "FF_ACC";
    case Mode::kFull:
      return "FULL";
    case Mode::kFault:
      return "FAULT";
  }
  return "?";
}

[[nodiscard]] constexpr const char* to_string(Reason r) {
  switch (r) {
    case Reason::kNone:
      return "none";
    case Reason::kRequest:
      return "request";
    case Reason::kAutostart:
      return "autostart: inputs healthy";
    case Reason::kNanInput:
      return "non-finite or absurd input: zero force";
    case Reason::kSampleStale:
      return "sensor sample arrived later than the limit";
    case Reason::kSeqGap:
      return "sensor samples missing beyond the limit";
    case Reason::kEstimateStale:
      return "estimate stale";
    case Reason::kEstimateDiverged:
      return "estimator diverged";
    case Reason::kSampleLost:
      return "no sensor sample within the timeout (dead or stalled source)";
    case Reason::kStreamConflict:
      return "a second publisher of samples or estimates";
    case Reason::kEstimateImplausible:
      return "estimate implausible";
    case Reason::kRecovered:
      return "estimate healthy again: force feedback fades back in";
    case Reason::kHostLost:
      return "no heartbeat from the host within the timeout";
  }
  return "?";
}

[[nodiscard]] constexpr const char* to_string(Refusal r) {
  switch (r) {
    case Refusal::kNone:
      return "accepted";
    case Refusal::kFaultLatched:
      return "fault latched: reset first";
    case Refusal::kNotFaulted:
      return "no fault to reset";
    case Refusal::kNotArmed:
      return "not armed: arm first";
    case Refusal::kAlreadyArmed:
      return "already armed or running";
    case Refusal::kUnstableGains:
      return "gains fail the closed-loop stability check";
    case Refusal::kNoSample:
      return "no sensor sample yet";
    case Refusal::kSampleStale:
      return "sensor input stale, gapped or non-finite";
    case Refusal::kEstimateUnhealthy:
      return "the mode needs the estimate, and it is stale or diverged";
    case Refusal::kSessionBusy:
      return "another session owns the controller";
    case Refusal::kBadMode:
      return "mode must be FF, FF_ACC or FULL";
    case Refusal::kBadValue:
      return "value non-finite or out of range, or session id 0";
    case Refusal::kRunning:
      return "gains change only when not running";
    case Refusal::kRateLimited:
      return "too many requests: rate limit";
    case Refusal::kStreamConflict:
      return "a second publisher of samples or estimates was heard recently";
    case Refusal::kUnauthenticated:
      return "unauthenticated: no valid MAC under the operators' key";
    case Refusal::kReplayed:
      return "replayed or out of order: auth_counter not above the session's last";
    case Refusal::kStale:
      return "stale: utime too far from the receiver's clock";
  }
  return "?";
}

enum class RequestKind : uint8_t { kArm = 1, kRun, kDisarm, kResetFault, kSetGains, kSetForceTarget };

template <typename Scalar>
struct SupervisorConfig {
  Gains<Scalar> gains{};
  uint32_t stable_modes = 0U;  ///< mode_bit()s of the modes the caller verified stable with `gains`
  Limits<Scalar> limits{};
  Scalar dt_s{};              ///< loop period, s
  Scalar mode_ramp_s{};       ///< a term fades in or out over this, s (> 0)
  Scalar fault_ramp_s{};      ///< a fault ramps the command to zero within this, s (> 0)
  Scalar max_sample_age_s{};  ///< later samples fault; <= 0: not checked (lockstep)
  int64_t max_seq_gap = 0;    ///< more missing samples than this fault
  OnEstimateLoss on_estimate_loss = OnEstimateLoss::kDegrade;
  bool estimate_signals = true;      ///< accelerations/velocities come from the estimate
  Mode autostart = Mode::kDisabled;  ///< kFF/kFFAcc/kFull: arm and run once inputs are healthy; else none
  int64_t recover_ticks = 0;         ///< > 0: leave the degraded state after this many healthy estimates
};

template <typename Scalar>
struct TickInput {
  Inputs<Scalar> estimate_inputs{};    ///< law inputs per signal source; f_des/fd_des are ignored
  Inputs<Scalar> sensor_inputs{};      ///< raw sensor signals (for the degraded mode); f_i unused
  bool sensor_signals_fitted = false;  ///< the sample carries xdd_h, xdd_r, xd_h, xd_r
  Scalar sample_age_s{};               ///< how late the sample arrived (lucid::SampleLateness), s
  int64_t seq_gap = 0;                 ///< samples missing just before this one
  EstimateHealth estimate = EstimateHealth::kStale;
  bool sample_plausible = true;  ///< false: an absurd (finite) sensor value, handled like a NaN
  bool drive_timeout = false;    ///< the drive applied zero for want of a command (its watchdog)
  bool stream_conflict = false;  ///< a second publisher of samples or estimates was heard recently
};

template <typename Scalar>
struct TickOutput {
  Command<Scalar> command;
  Mode mode;
  bool degraded;
  bool ramping;        ///< a term weight or the fault ramp is between its ends
  Reason transition;   ///< kNone unless mode or degraded changed on this tick
  Mode previous_mode;  ///< mode before this tick
};

template <typename Scalar>
struct RequestIn {
  RequestKind kind;
  int64_t session;
  Mode mode;              ///< kRun
  Gains<Scalar> gains;    ///< kSetGains
  uint32_t stable_modes;  ///< kSetGains: the caller's verdict per mode
  Scalar f_des_n;         ///< kSetForceTarget
};

struct RequestOut {
  bool accepted;
  Refusal refusal;
};

namespace flag {
constexpr uint32_t kDegraded = 8U;
constexpr uint32_t kRamping = 16U;
}  // namespace flag

template <typename Scalar>
class Supervisor {
 public:
  /// The shortest way back after the drive's watchdog zero, s (10 ticks at 5 kHz).
  static constexpr Scalar kReentryMinS = Scalar(0.002);

  explicit Supervisor(const SupervisorConfig<Scalar>& c)
      : c_(c),
        autostart_pending_(is_running(c.autostart)),
        // Counted in ticks, so the fault ramp ends exactly on the tick fault_ramp_s allows.
        fault_ramp_ticks_(
            std::max<int64_t>(1, static_cast<int64_t>(std::ceil(c.fault_ramp_s / c.dt_s - Scalar(1e-3))))) {}

  [[nodiscard]] Mode mode() const { return mode_; }
  [[nodiscard]] bool degraded() const { return degraded_; }
  [[nodiscard]] uint32_t faults() const { return faults_; }
  [[nodiscard]] int64_t owner_session() const { return owner_; }
  [[nodiscard]] const Gains<Scalar>& gains() const { return c_.gains; }
  [[nodiscard]] Scalar force_target_n() const { return f_des_target_; }
  [[nodiscard]] const SupervisorConfig<Scalar>& config() const { return c_; }
  /// Times the drive's watchdog zero restarted the terms (re-entry ramps).
  [[nodiscard]] int64_t drive_restarts() const { return drive_restarts_; }
  /// Times the degraded state ended by itself (recover_ticks > 0).
  [[nodiscard]] int64_t recoveries() const { return recoveries_; }

  /// No sensor sample arrived within the caller's timeout: the source is dead or stalled.
  /// Faults when engaged (there is no sample to answer, so nothing is commanded until a new
  /// one arrives; the drive's own watchdog holds zero). Returns the transition reason, or
  /// kNone when nothing changed.
  [[nodiscard]] Reason sample_lost() {
    if (!engaged() || mode_ == Mode::kFault) return Reason::kNone;
    enter_fault(fault::kSampleLost, Reason::kSampleLost, /*ramp=*/false);
    reported_mode_ = mode_;
    reported_degraded_ = degraded_;
    return Reason::kSampleLost;
  }

  /// The host that supervises this loop went silent (the interface board's heartbeat
  /// watchdog). Faults when engaged; unlike a lost sample the loop still runs, so the command
  /// ramps to zero within fault_ramp_s over the next steps. Returns the transition reason, or
  /// kNone when nothing changed.
  [[nodiscard]] Reason host_lost() {
    if (!engaged() || mode_ == Mode::kFault) return Reason::kNone;
    enter_fault(fault::kHostLost, Reason::kHostLost, /*ramp=*/true);
    reported_mode_ = mode_;
    reported_degraded_ = degraded_;
    return Reason::kHostLost;
  }

  [[nodiscard]] RequestOut request(const RequestIn<Scalar>& r) {
    if (r.session == 0) return refuse(Refusal::kBadValue);
    if (owner_ != 0 && r.session != owner_ && r.kind != RequestKind::kResetFault) return refuse(Refusal::kSessionBusy);
    switch (r.kind) {
      case RequestKind::kArm:
        if (mode_ == Mode::kFault) return refuse(Refusal::kFaultLatched);
        if (mode_ != Mode::kDisabled) return refuse(Refusal::kAlreadyArmed);
        if (const Refusal why = arm_check(Mode::kArmed); why != Refusal::kNone) return refuse(why);
        autostart_pending_ = false;
        owner_ = r.session;
        set_mode(Mode::kArmed, Reason::kRequest);
        return accept();
      case RequestKind::kRun:
        if (!is_running(r.mode)) return refuse(Refusal::kBadMode);
        if (mode_ == Mode::kFault) return refuse(Refusal::kFaultLatched);
        if (mode_ == Mode::kDisabled) return refuse(Refusal::kNotArmed);
        if (const Refusal why = arm_check(r.mode); why != Refusal::kNone) return refuse(why);
        degraded_ = false;
        set_mode(r.mode, Reason::kRequest);
        return accept();
      case RequestKind::kDisarm:
        if (mode_ == Mode::kFault) return refuse(Refusal::kFaultLatched);
        autostart_pending_ = false;
        degraded_ = false;
        owner_ = 0;
        set_mode(Mode::kDisabled, Reason::kRequest);
        return accept();
      case RequestKind::kResetFault:
        if (mode_ != Mode::kFault) return refuse(Refusal::kNotFaulted);
        faults_ = 0U;
        owner_ = 0;
        degraded_ = false;
        set_mode(Mode::kDisabled, Reason::kRequest);
        return accept();
      case RequestKind::kSetGains:
        if (is_running(mode_)) return refuse(Refusal::kRunning);
        if (!(std::isfinite(r.gains.robot_mass_kg) && std::isfinite(r.gains.kp_acc_kg) &&
              std::isfinite(r.gains.ki_acc_n_s_per_m) && std::isfinite(r.gains.kp_force) &&
              std::isfinite(r.gains.kd_force_s))) {
          return refuse(Refusal::kBadValue);
        }
        if ((r.stable_modes & kArmNeedsStable) != kArmNeedsStable) return refuse(Refusal::kUnstableGains);
        c_.gains = r.gains;
        c_.stable_modes = r.stable_modes;
        return accept();
      case RequestKind::kSetForceTarget:
        if (mode_ == Mode::kFault) return refuse(Refusal::kFaultLatched);
        if (!std::isfinite(r.f_des_n) || std::fabs(r.f_des_n) > c_.limits.force_limit_n) {
          return refuse(Refusal::kBadValue);
        }
        f_des_target_ = r.f_des_n;
        return accept();
    }
    return refuse(Refusal::kBadValue);
  }

  [[nodiscard]] TickOutput<Scalar> step(const TickInput<Scalar>& in) {
    TickOutput<Scalar> out{};
    out.previous_mode = reported_mode_;
    ++tick_;
    have_sample_ = true;
    last_ = in;

    // Safety checks first. They latch a fault only while the supervisor is engaged (armed,
    // running or still fading out): DISABLED at zero force just refuses to arm on bad inputs.
    const bool nan = !inputs_finite(in) || !in.sample_plausible;
    const bool stale = c_.max_sample_age_s > Scalar(0) && in.sample_age_s > c_.max_sample_age_s;
    const bool gap = in.seq_gap > c_.max_seq_gap;
    if (in.drive_timeout && engaged()) {
      // The drive applied zero: whatever comes next starts from zero, never with a step. The
      // way back takes as long as the zero lasted (at least kReentryMinS, at most mode_ramp_s):
      // a 2 ms blip costs 2 ms, a 0.2 s stall the whole bumpless ramp.
      ++drive_restarts_;
      ++zero_run_;
      w_ff_ = w_acc_ = w_force_ = held_weight_ = Scalar(0);
      f_prev_ = Scalar(0);
      fault_from_n_ = Scalar(0);
      f_des_ = Scalar(0);
    } else if (zero_run_ > 0) {
      const Scalar min_ticks = std::ceil(kReentryMinS / c_.dt_s - Scalar(1e-3));
      const Scalar ramp_ticks = c_.mode_ramp_s / c_.dt_s;
      Scalar step = Scalar(1) / std::clamp(static_cast<Scalar>(zero_run_), std::min(min_ticks, ramp_ticks), ramp_ticks);
      // A zero that cut a way back short does not make the next one faster while the cut one
      // would still have been under way (a short zero 9 ticks into the way back from a 0.3 s
      // stall must not bring the force back within 5 ms); after that, short zeros get their
      // own short ramps again (a loaded host loop has many).
      if (tick_ < reentry_end_tick_) step = std::min(step, reentry_last_step_);
      reentry_step_ = reentry_last_step_ = step;
      reentry_end_tick_ = tick_ + static_cast<int64_t>(std::ceil(Scalar(1) / step - Scalar(1e-3)));
      zero_run_ = 0;
    }
    if (!engaged()) {
      // nothing to stop
    } else if (nan) {
      enter_fault(fault::kNanInput, Reason::kNanInput, /*ramp=*/false);
    } else if (in.stream_conflict) {
      // Whose was the last command? Not known: zero at once, like a NaN.
      enter_fault(fault::kStreamConflict, Reason::kStreamConflict, /*ramp=*/false);
    } else if (stale) {
      enter_fault(fault::kSampleStale, Reason::kSampleStale, true);
    } else if (gap) {
      enter_fault(fault::kSeqGap, Reason::kSeqGap, true);
    }

    // The estimate: needed by the force feedback, and by every term when signals come from it.
    if (is_running(mode_) && in.estimate != EstimateHealth::kOk && needs_estimate(mode_) && !degraded_) {
      const Reason why = in.estimate == EstimateHealth::kStale         ? Reason::kEstimateStale
                         : in.estimate == EstimateHealth::kImplausible ? Reason::kEstimateImplausible
                                                                       : Reason::kEstimateDiverged;
      if (c_.on_estimate_loss == OnEstimateLoss::kDegrade && in.sensor_signals_fitted) {
        degraded_ = true;
        degraded_from_ = mode_;
        healthy_ticks_ = 0;
        held_force_n_ = w_force_ * last_force_term_n_;  // the force-feedback part now applied
        held_weight_ = Scalar(1);
        w_force_ = Scalar(0);
        if (mode_ == Mode::kFull) mode_ = Mode::kFFAcc;
        reason_ = why;
      } else {
        enter_fault(fault::kEstimate, why, true);
      }
    }

    // Recovery from the degraded state, when configured: a healthy estimate for recover_ticks.
    if (degraded_ && is_running(mode_) && c_.recover_ticks > 0) {
      healthy_ticks_ = in.estimate == EstimateHealth::kOk ? healthy_ticks_ + 1 : 0;
      if (healthy_ticks_ >= c_.recover_ticks) {
        degraded_ = false;
        mode_ = degraded_from_;  // w_force fades in from zero: bumpless
        reason_ = Reason::kRecovered;
        ++recoveries_;
      }
    }

    // Autostart: one shot, only from DISABLED with healthy inputs.
    if (autostart_pending_ && mode_ == Mode::kDisabled && arm_check(c_.autostart) == Refusal::kNone) {
      autostart_pending_ = false;
      set_mode(c_.autostart, Reason::kAutostart);
    }

    if (mode_ == Mode::kFault) {
      fault_ticks_ = std::min(fault_ticks_ + 1, fault_ramp_ticks_);
      const Scalar left = Scalar(fault_ramp_ticks_ - fault_ticks_) / Scalar(fault_ramp_ticks_);
      const Scalar f = fault_from_n_ * left;
      out.command = Command<Scalar>{f, Scalar(0), Scalar(0), Scalar(0), f, flag::kSafeStop};
      out.ramping = f != Scalar(0);
      if (out.ramping) out.command.flags |= flag::kRamping;
      w_ff_ = w_acc_ = w_force_ = held_weight_ = Scalar(0);
      last_force_term_n_ = Scalar(0);
      f_prev_ = f;
    } else {
      advance_weights();
      advance_force_target();
      if (!engaged()) {  // DISABLED and faded out: zero force, whatever the inputs
        out.command = Command<Scalar>{Scalar(0), Scalar(0), Scalar(0), Scalar(0), Scalar(0), 0U};
        f_prev_ = Scalar(0);
        last_force_term_n_ = Scalar(0);
        return report(out);
      }
      // Degraded: the sensors' signals at once. Back from it: the estimate's fade back in.
      if (degraded_ && c_.estimate_signals) w_est_ = Scalar(0);
      Inputs<Scalar> law_in =
          w_est_ >= Scalar(1) ? in.estimate_inputs : blend(in.sensor_inputs, in.estimate_inputs, w_est_);
      law_in.f_i = in.estimate_inputs.f_i;
      law_in.fd_i = in.estimate_inputs.fd_i;
      law_in.f_des = f_des_;
      law_in.fd_des = fd_des_;
      const TermValues<Scalar> t = term_values(c_.gains, law_in);
      if (!degraded_) last_force_term_n_ = t.f_fb_force;
      const Scalar force_part = held_weight_ * held_force_n_ + (degraded_ ? Scalar(0) : w_force_ * t.f_fb_force);
      out.command =
          limit(TermValues<Scalar>{w_ff_ * t.f_ff, w_acc_ * t.f_fb_acc, force_part}, c_.limits, f_prev_, c_.dt_s);
      out.ramping = ramping();
      if (out.ramping) out.command.flags |= flag::kRamping;
      if (degraded_) out.command.flags |= flag::kDegraded;
      f_prev_ = out.command.f_r;
    }
    return report(out);
  }

 private:
  /// Fills mode, degraded and the transition (reported once, on the tick it happens).
  [[nodiscard]] TickOutput<Scalar> report(TickOutput<Scalar>& out) {
    out.mode = mode_;
    out.degraded = degraded_;
    out.transition = mode_ != reported_mode_ || degraded_ != reported_degraded_ ? reason_ : Reason::kNone;
    reported_mode_ = mode_;
    reported_degraded_ = degraded_;
    return out;
  }

  /// (1 - w) a + w b for the signals of the law (f_i, fd_i are the caller's).
  [[nodiscard]] static Inputs<Scalar> blend(const Inputs<Scalar>& a, const Inputs<Scalar>& b, Scalar w) {
    Inputs<Scalar> out = b;
    out.xdd_h = (Scalar(1) - w) * a.xdd_h + w * b.xdd_h;
    out.xdd_r = (Scalar(1) - w) * a.xdd_r + w * b.xdd_r;
    out.xd_h = (Scalar(1) - w) * a.xd_h + w * b.xd_h;
    out.xd_r = (Scalar(1) - w) * a.xd_r + w * b.xd_r;
    return out;
  }

  [[nodiscard]] static RequestOut accept() { return {true, Refusal::kNone}; }
  [[nodiscard]] static RequestOut refuse(Refusal why) { return {false, why}; }

  [[nodiscard]] bool needs_estimate(Mode m) const { return m == Mode::kFull || (is_running(m) && c_.estimate_signals); }

  [[nodiscard]] static bool inputs_finite(const TickInput<Scalar>& in) {
    const Inputs<Scalar>& e = in.estimate_inputs;
    const Inputs<Scalar>& s = in.sensor_inputs;
    return std::isfinite(e.xdd_h) && std::isfinite(e.xdd_r) && std::isfinite(e.xd_h) && std::isfinite(e.xd_r) &&
           std::isfinite(e.f_i) && std::isfinite(e.fd_i) &&
           (!in.sensor_signals_fitted ||
            (std::isfinite(s.xdd_h) && std::isfinite(s.xdd_r) && std::isfinite(s.xd_h) && std::isfinite(s.xd_r))) &&
           std::isfinite(in.sample_age_s);
  }

  /// Conditions for arming into (or running in) mode `m`.
  [[nodiscard]] Refusal arm_check(Mode m) const {
    const uint32_t needed = m == Mode::kArmed ? kArmNeedsStable : mode_bit(m);
    if ((c_.stable_modes & needed) != needed) return Refusal::kUnstableGains;
    if (!have_sample_) return Refusal::kNoSample;
    const bool stale = c_.max_sample_age_s > Scalar(0) && last_.sample_age_s > c_.max_sample_age_s;
    if (stale || last_.seq_gap > c_.max_seq_gap || !inputs_finite(last_) || !last_.sample_plausible) {
      return Refusal::kSampleStale;
    }
    if (last_.stream_conflict) return Refusal::kStreamConflict;
    // A diverged estimator blocks arming; a missing one only blocks the modes that need it
    // (FF and FF_ACC on the raw sensors may run without an estimator).
    if (last_.estimate == EstimateHealth::kDiverged || last_.estimate == EstimateHealth::kImplausible) {
      return Refusal::kEstimateUnhealthy;
    }
    const bool wants_estimate = m == Mode::kArmed ? c_.estimate_signals : needs_estimate(m);
    if (wants_estimate && last_.estimate != EstimateHealth::kOk) return Refusal::kEstimateUnhealthy;
    return Refusal::kNone;
  }

  void set_mode(Mode m, Reason why) {
    reentry_step_ = Scalar(0);  // a requested change fades at the normal rate
    reentry_end_tick_ = 0;
    mode_ = m;
    reason_ = why;
  }

  void enter_fault(uint32_t bit, Reason why, bool ramp) {
    faults_ |= bit;
    autostart_pending_ = false;
    if (mode_ != Mode::kFault) {
      fault_from_n_ = ramp ? f_prev_ : Scalar(0);
      fault_ticks_ = 0;
    } else if (!ramp) {
      fault_from_n_ = Scalar(0);
    }
    if (mode_ != Mode::kFault) reason_ = why;
    mode_ = Mode::kFault;
    degraded_ = false;
  }

  static void toward(Scalar& w, Scalar target, Scalar step) {
    w = w < target ? std::min(target, w + step) : std::max(target, w - step);
  }

  void advance_weights() {
    const Scalar step = reentry_step_ > Scalar(0) ? reentry_step_ : c_.dt_s / c_.mode_ramp_s;
    const bool run = is_running(mode_);
    toward(w_ff_, run ? Scalar(1) : Scalar(0), step);
    toward(w_acc_, run && mode_ != Mode::kFF ? Scalar(1) : Scalar(0), step);
    toward(w_force_, mode_ == Mode::kFull ? Scalar(1) : Scalar(0), step);
    toward(held_weight_, Scalar(0), step);  // a held force-feedback part fades out
    toward(w_est_, Scalar(1), step);        // back from degraded: the estimate's signals fade in
    if (reentry_step_ > Scalar(0) && !ramping()) reentry_step_ = Scalar(0);  // back in: normal ramps again
  }

  void advance_force_target() {
    const Scalar step = c_.limits.force_limit_n * c_.dt_s / c_.mode_ramp_s;
    const Scalar before = f_des_;
    toward(f_des_, f_des_target_, step);
    fd_des_ = (f_des_ - before) / c_.dt_s;
  }

  /// Armed, running, or a term still fading out after a disarm.
  [[nodiscard]] bool engaged() const {
    return mode_ != Mode::kDisabled || w_ff_ > Scalar(0) || w_acc_ > Scalar(0) || w_force_ > Scalar(0) ||
           held_weight_ > Scalar(0);
  }

  [[nodiscard]] bool ramping() const {
    const auto mid = [](Scalar w) { return w > Scalar(0) && w < Scalar(1); };
    return mid(w_ff_) || mid(w_acc_) || mid(w_force_) || held_weight_ > Scalar(0) || f_des_ != f_des_target_ ||
           mid(w_est_);
  }

  SupervisorConfig<Scalar> c_;
  Mode mode_ = Mode::kDisabled;
  bool degraded_ = false;
  bool autostart_pending_;
  bool have_sample_ = false;
  uint32_t faults_ = 0U;
  int64_t owner_ = 0;
  TickInput<Scalar> last_{};
  Scalar w_ff_ = Scalar(0), w_acc_ = Scalar(0), w_force_ = Scalar(0);
  Scalar held_weight_ = Scalar(0);
  Scalar w_est_ = Scalar(1);  ///< weight of the estimate's signals against the sensors' (degraded: 0)
  Scalar held_force_n_ = Scalar(0);
  Scalar last_force_term_n_ = Scalar(0);
  Scalar f_prev_ = Scalar(0);
  Scalar fault_from_n_ = Scalar(0);
  int64_t fault_ramp_ticks_;
  int64_t fault_ticks_ = 0;
  Scalar f_des_ = Scalar(0), fd_des_ = Scalar(0), f_des_target_ = Scalar(0);
  Reason reason_ = Reason::kNone;
  Mode degraded_from_ = Mode::kFull;
  int64_t healthy_ticks_ = 0;
  int64_t recoveries_ = 0;
  int64_t drive_restarts_ = 0;
  int64_t zero_run_ = 0;                  ///< consecutive samples whose drive applied zero
  Scalar reentry_step_ = Scalar(0);       ///< > 0: the weights' step per tick on the way back from a drive zero
  Scalar reentry_last_step_ = Scalar(0);  ///< the step of the last way back from a drive zero
  int64_t reentry_end_tick_ = 0;          ///< tick_ at which that way back would have ended
  int64_t tick_ = 0;                      ///< samples stepped
  Mode reported_mode_ = Mode::kDisabled;
  bool reported_degraded_ = false;
};

}  // namespace lucid::controller
