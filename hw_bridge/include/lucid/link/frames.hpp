// SPDX-License-Identifier: MIT
#pragma once
// The board link's frames, one codec for the interface board's firmware and the host bridge.
//
// On the wire a frame is 0x00, COBS(header | payload | CRC-32C), 0x00: a delimiter on both
// sides, so damage to one delimiter costs only its own frame, never the next one:
//   header   8 bytes: protocol version u8, frame type u8, payload length u16, seq u32
//   payload  0 .. kMaxPayload bytes, the frame type's fields in order, little-endian
//   CRC-32C  4 bytes over header and payload (crc32c.hpp says why CRC-32C)
// Board -> host: TELEMETRY (per tick, or every n-th), STATUS (counters, identity), ACK (with a
// reason: kOk acknowledges, anything else is a NACK). Host -> board: HEARTBEAT, REQUEST,
// CONFIG, MODEL (the attachment-agnostic estimator's calibration), HOST_COMMAND (host-loop
// mode), PIL_SENSOR (processor in the loop).
// Each payload lists its fields once (visit()); the writer, the reader and the static_asserted
// wire size all come from that list. Portable: no heap, no exceptions; floats are binary32 (the
// board computes in float). What the values mean and whether they are acceptable is the
// receiver's business (the board validates CONFIG and REQUEST); the codec checks the framing.

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "lucid/link/cobs.hpp"
#include "lucid/link/crc32c.hpp"
#include "lucid/link/wire.hpp"

namespace lucid::link {

/// 2: MODEL and CONFIG.estimator_model; 3: MODEL's offset tracking; 4: MODEL's session_offset_dof,
/// interaction_noise_n2_s2, force_variance_scale
constexpr uint8_t kProtocolVersion = 4;
constexpr std::size_t kHeaderSize = 8;
constexpr std::size_t kCrcSize = 4;
constexpr std::size_t kMaxPayload = 160;
constexpr std::size_t kMaxFrameSize = kHeaderSize + kMaxPayload + kCrcSize;
/// Encoded frame plus its two delimiters: the most a frame takes on the wire.
constexpr std::size_t kMaxWireSize = cobs_max_encoded_size(kMaxFrameSize) + 2;
/// A frame with `payload` bytes on the wire.
constexpr std::size_t wire_frame_size(std::size_t payload) {
  return cobs_max_encoded_size(kHeaderSize + payload + kCrcSize) + 2;
}

enum class FrameType : uint8_t {
  kTelemetry = 0x01,
  kStatus = 0x02,
  kAck = 0x03,
  kHeartbeat = 0x10,
  kRequest = 0x11,
  kConfig = 0x12,
  kHostCommand = 0x13,
  kPilSensor = 0x14,
  kModel = 0x15,
};

/// Why the board refused a frame (AckPayload::reason); kOk acknowledges it.
enum class AckReason : uint8_t {
  kOk = 0,
  kBadPayload = 1,    ///< the payload does not have its type's size
  kUnknownType = 2,   ///< a frame type the board does not take
  kOutOfRange = 3,    ///< a value outside its allowed range (AckPayload::detail: the field's index)
  kNonFinite = 4,     ///< a NaN or infinite value (detail: the field's index)
  kUnstable = 5,      ///< CONFIG whose closed loop fails the stability check; the old one is kept
  kWrongSession = 6,  ///< REQUEST or HOST_COMMAND of another session than the armed one
  kWrongState = 7,    ///< a request the supervisor does not take in its state
  kWrongMode = 8,     ///< HOST_COMMAND in board-loop mode, PIL_SENSOR without PIL
  kRefused = 9,       ///< a REQUEST the supervisor refused (detail: controller::Refusal)
  kNoConfig = 10,     ///< a REQUEST before any CONFIG was acknowledged
  kRateLimited = 11,  ///< more REQUEST/CONFIG frames than the board takes per second
  kNoModel = 12,      ///< a CONFIG for the agnostic estimator before any MODEL was acknowledged
};

/// The sensor values of one tick (sensor_sample_t's, in float).
struct SensorBlock {
  float x_r = 0, xd_r = 0, xdd_r = 0, f_r = 0, x_h = 0, xd_h = 0, xdd_h = 0, f_i = 0;
  uint16_t valid = 0;  ///< sensor_bits.hpp's bits
  uint16_t fresh = 0;
  template <class Self, class V>
  static constexpr void visit(Self& s, V& v) {
    v(s.x_r), v(s.xd_r), v(s.xdd_r), v(s.f_r), v(s.x_h), v(s.xd_h), v(s.xdd_h), v(s.f_i), v(s.valid), v(s.fresh);
  }
};

/// TelemetryPayload::flags.
namespace telemetry_flag {
constexpr uint8_t kControllerFlags = 0x3FU;  ///< the controller's flag::* bits (actuator_cmd_t.FLAG_*)
constexpr uint8_t kCommandTimeout = 64U;     ///< host loop: zero for want of a fresh HOST_COMMAND
}  // namespace telemetry_flag

/// Board -> host, per tick (header seq: the board's tick).
struct TelemetryPayload {
  static constexpr FrameType kType = FrameType::kTelemetry;
  uint32_t stream_id = 0;       ///< the board's boot nonce: a new one is a new stream
  uint32_t sample_time_us = 0;  ///< board clock at the sample
  SensorBlock sensor;
  float f_i = 0, fd_i = 0, var_f_i = 0, xd_r = 0, xdd_r = 0, xd_h = 0, xdd_h = 0;  ///< the board's estimate
  uint16_t estimate_status = 0;                                                    ///< sensor_bits.hpp's estimate bits
  float f_cmd = 0;                                                                 ///< the force applied this tick, N
  uint8_t mode = 0;           ///< supervisor mode (controller::Mode; actuator_cmd_t.MODE_*)
  uint8_t flags = 0;          ///< the command's flags (controller flag::*; actuator_cmd_t.FLAG_*)
  uint16_t fault_bits = 0;    ///< why the supervisor faulted (controller fault::*; 0: none)
  uint16_t loop_time_us = 0;  ///< computation time of the previous tick
  uint32_t pil_tick = 0;      ///< processor in the loop: the PIL_SENSOR tick this tick computed on (0 otherwise)
  template <class Self, class V>
  static constexpr void visit(Self& s, V& v) {
    v(s.stream_id), v(s.sample_time_us);
    SensorBlock::visit(s.sensor, v);
    v(s.f_i), v(s.fd_i), v(s.var_f_i), v(s.xd_r), v(s.xdd_r), v(s.xd_h), v(s.xdd_h), v(s.estimate_status);
    v(s.f_cmd), v(s.mode), v(s.flags), v(s.fault_bits), v(s.loop_time_us), v(s.pil_tick);
  }
};

/// The parts of a board tick, timed apart (StatusPayload::part_cycles_mean).
enum TickPart : int {
  kPartReceive = 0,  ///< link bytes decoded (HEARTBEAT, PIL_SENSOR, ...) and the sample read
  kPartEstimator,    ///< the estimator's step
  kPartControl,      ///< supervisor, control law, the board's safety layer, the actuator
  kPartFrames,       ///< TELEMETRY and STATUS encoded (COBS, CRC) into the outbox
  kPartTransmit,     ///< the outbox into the transmit ring and the UART started
  kTickParts
};

/// Board -> host, a few times a second and on connect: counters and identity (the handshake).
struct StatusPayload {
  static constexpr FrameType kType = FrameType::kStatus;
  uint8_t protocol_version = kProtocolVersion;
  uint8_t loop_mode = 0;            ///< board loop, host loop
  uint8_t mode = 0;                 ///< supervisor mode (controller::Mode)
  uint8_t pil = 0;                  ///< 1: the sensors come from PIL_SENSOR
  uint32_t firmware_build = 0;      ///< build id of the firmware
  uint32_t config_fingerprint = 0;  ///< config_fingerprint() of the CONFIG (and MODEL) in effect
  uint32_t uptime_ms = 0;
  uint32_t frames_rx = 0, crc_errors = 0, cobs_errors = 0, length_errors = 0;
  uint32_t overruns = 0;  ///< ticks whose computation missed the period
  uint16_t max_loop_us = 0;
  uint32_t heartbeat_misses = 0;   ///< heartbeat timeouts since boot
  uint64_t heartbeat_echo_us = 0;  ///< host_time_us of the last heartbeat (the host's round trip)
  uint32_t stream_id = 0;          ///< TELEMETRY's stream_id
  uint32_t session = 0;            ///< the link session the board follows (the last HEARTBEAT's)
  uint32_t owner = 0;              ///< client session that armed the supervisor (0: none)
  uint16_t faults = 0;             ///< latched fault bits (controller fault::*)
  uint8_t transition_reason = 0;   ///< controller::Reason of the last mode change
  uint8_t degraded = 0;            ///< 1: force feedback dropped (estimate lost)
  float f_des = 0;                 ///< force target in effect, N
  float kp_acc_kg = 0, ki_acc_n_s_per_m = 0, kp_force = 0, kd_force_s = 0, robot_mass_kg = 0;  ///< gains in effect
  uint32_t stale_frames = 0;         ///< host frames dropped: seq not after the session's last one
  uint32_t requests_dropped = 0;     ///< REQUEST/CONFIG frames over the rate limit
  uint32_t commands_rejected = 0;    ///< HOST_COMMANDs the board's command gate refused
  uint32_t tx_dropped = 0;           ///< board frames that found the transmit buffer full
  uint32_t watchdog_zero_ticks = 0;  ///< host loop: ticks at zero for want of a fresh HOST_COMMAND
  uint32_t heartbeat_age_us = 0;     ///< board time since heartbeat_echo_us arrived: the host's round trip is
                                     ///< (now - heartbeat_echo_us) - heartbeat_age_us
  /// Cost of a whole tick (interrupt entry to exit) in CPU cycles: DWT CYCCNT on silicon,
  /// SysTick under QEMU (-icount shift=0: one instruction per cycle, no wait states); 0: not measured.
  uint32_t tick_cycles_last = 0, tick_cycles_max = 0, tick_cycles_mean = 0;
  uint8_t cycle_source = 0;        ///< 0 none, 1 DWT CYCCNT, 2 SysTick
  uint32_t config_cycles_max = 0;  ///< the costliest tick that took a CONFIG (disabled, zero force): not in the above
  uint32_t pil_superseded = 0;     ///< PIL: samples replaced by a newer one before a tick used them
  uint32_t pil_host_silent = 0;    ///< PIL lockstep: waits for a sample given up (no heartbeat either)
  /// Mean cycles of a tick's parts, same source and ticks as tick_cycles_mean (saturated at
  /// 65535), in TickPart order: receive, estimator, control, frames, transmit.
  uint16_t part_cycles_mean[kTickParts] = {};
  template <class Self, class V>
  static constexpr void visit(Self& s, V& v) {
    v(s.protocol_version), v(s.loop_mode), v(s.mode), v(s.pil), v(s.firmware_build), v(s.config_fingerprint);
    v(s.uptime_ms), v(s.frames_rx), v(s.crc_errors), v(s.cobs_errors), v(s.length_errors), v(s.overruns);
    v(s.max_loop_us), v(s.heartbeat_misses), v(s.heartbeat_echo_us);
    v(s.stream_id), v(s.session), v(s.owner), v(s.faults), v(s.transition_reason), v(s.degraded), v(s.f_des);
    v(s.kp_acc_kg), v(s.ki_acc_n_s_per_m), v(s.kp_force), v(s.kd_force_s), v(s.robot_mass_kg);
    v(s.stale_frames), v(s.requests_dropped), v(s.commands_rejected), v(s.tx_dropped), v(s.watchdog_zero_ticks);
    v(s.heartbeat_age_us), v(s.tick_cycles_last), v(s.tick_cycles_max), v(s.tick_cycles_mean), v(s.cycle_source);
    v(s.config_cycles_max);
    v(s.pil_superseded), v(s.pil_host_silent);
    for (auto& p : s.part_cycles_mean) v(p);
  }
};

/// Board -> host: the answer to a REQUEST, CONFIG, HOST_COMMAND or unknown frame.
struct AckPayload {
  static constexpr FrameType kType = FrameType::kAck;
  uint8_t acked_type = 0;
  uint32_t acked_seq = 0;
  uint8_t reason = 0;  ///< AckReason
  int32_t detail = 0;  ///< e.g. the index of the offending field
  template <class Self, class V>
  static constexpr void visit(Self& s, V& v) {
    v(s.acked_type), v(s.acked_seq), v(s.reason), v(s.detail);
  }
};

/// Host -> board, at least every heartbeat timeout: the host is alive.
struct HeartbeatPayload {
  static constexpr FrameType kType = FrameType::kHeartbeat;
  uint32_t session = 0;       ///< the host's session (a REQUEST's session must match)
  uint64_t host_time_us = 0;  ///< echoed in STATUS
  template <class Self, class V>
  static constexpr void visit(Self& s, V& v) {
    v(s.session), v(s.host_time_us);
  }
};

/// Values equal controller::RequestKind and controller_request_t.KIND_*.
enum class RequestAction : uint8_t { kArm = 1, kRun = 2, kDisarm = 3, kReset = 4, kSetGains = 5, kSetForceTarget = 6 };

/// Host -> board: controller_request_t's content, for the live session only.
struct RequestPayload {
  static constexpr FrameType kType = FrameType::kRequest;
  uint32_t session = 0;         ///< the link session (the HEARTBEAT's): another is refused
  uint32_t client_session = 0;  ///< the requesting client (controller_request_t.session_id's low 32 bits)
  uint8_t action = 0;           ///< RequestAction
  uint8_t mode = 0;             ///< kRun: the mode to run in (controller::Mode)
  float f_des = 0;              ///< kSetForceTarget, N
  float robot_mass_kg = 0, kp_acc_kg = 0, ki_acc_n_s_per_m = 0, kp_force = 0, kd_force_s = 0;  ///< kSetGains
  template <class Self, class V>
  static constexpr void visit(Self& s, V& v) {
    v(s.session), v(s.client_session), v(s.action), v(s.mode);
    v(s.f_des), v(s.robot_mass_kg), v(s.kp_acc_kg), v(s.ki_acc_n_s_per_m), v(s.kp_force), v(s.kd_force_s);
  }
};

/// Host -> board: the model, gains and limits. The board validates every field (ranges, the
/// stability check) and NACKs with the old configuration kept.
struct ConfigPayload {
  static constexpr FrameType kType = FrameType::kConfig;
  float robot_mass_kg = 0, human_mass_kg = 0, stiffness_n_per_m = 0, damping_n_s_per_m = 0;
  float loop_rate_hz = 0, force_limit_n = 0, fault_ramp_s = 0, mode_ramp_s = 0;
  float heartbeat_timeout_s = 0, command_timeout_s = 0;
  float kp_acc_kg = 0, ki_acc_n_s_per_m = 0, kp_force = 0, kd_force_s = 0;
  float position_std_m = 0, velocity_std_m_per_s = 0, acceleration_std_m_per_s2 = 0;
  float human_force_rate_std_n_per_s = 0, acceleration_process_std_m_per_s2 = 0, initial_force_std_n = 0;
  float max_estimate_n = 0, max_speed_m_per_s = 0, max_acceleration_m_per_s2 = 0;
  uint8_t loop_mode = 0;              ///< board loop, host loop
  uint16_t telemetry_decimation = 1;  ///< TELEMETRY every n-th tick
  float robot_friction_n_s_per_m = 0, force_std_n = 0, slew_rate_n_per_s = 0, nis_gate_probability = 0;
  float stale_after_s = 0, measurement_delay_s = 0, recover_after_s = 0, status_rate_hz = 0;
  uint32_t max_seq_gap = 0;
  uint8_t measurement_bits = 0;  ///< sensor_bit::* the estimator may use (x_r among them)
  uint8_t on_estimate_loss = 0;  ///< controller::OnEstimateLoss
  uint8_t autostart = 0;         ///< controller::Mode to arm and run in when healthy (0: none)
  uint8_t signal_source = 0;     ///< 0: the law's accelerations and velocities from the estimate; 1: the sensors
  float max_estimate_step_n = 0, max_estimate_rate_n_per_s = 0;  ///< the estimate's plausibility bounds
  uint8_t estimator_model = 0;  ///< EstimatorModel: the bench filter, or the agnostic one with its MODEL
  uint32_t model_crc = 0;       ///< kAgnostic: payload_crc() of the MODEL it runs on (the board refuses another)
  template <class Self, class V>
  static constexpr void visit(Self& s, V& v) {
    v(s.robot_mass_kg), v(s.human_mass_kg), v(s.stiffness_n_per_m), v(s.damping_n_s_per_m);
    v(s.loop_rate_hz), v(s.force_limit_n), v(s.fault_ramp_s), v(s.mode_ramp_s);
    v(s.heartbeat_timeout_s), v(s.command_timeout_s);
    v(s.kp_acc_kg), v(s.ki_acc_n_s_per_m), v(s.kp_force), v(s.kd_force_s);
    v(s.position_std_m), v(s.velocity_std_m_per_s), v(s.acceleration_std_m_per_s2);
    v(s.human_force_rate_std_n_per_s), v(s.acceleration_process_std_m_per_s2), v(s.initial_force_std_n);
    v(s.max_estimate_n), v(s.max_speed_m_per_s), v(s.max_acceleration_m_per_s2);
    v(s.loop_mode), v(s.telemetry_decimation);
    v(s.robot_friction_n_s_per_m), v(s.force_std_n), v(s.slew_rate_n_per_s), v(s.nis_gate_probability);
    v(s.stale_after_s), v(s.measurement_delay_s), v(s.recover_after_s), v(s.status_rate_hz);
    v(s.max_seq_gap), v(s.measurement_bits), v(s.on_estimate_loss), v(s.autostart), v(s.signal_source);
    v(s.max_estimate_step_n), v(s.max_estimate_rate_n_per_s), v(s.estimator_model), v(s.model_crc);
  }
};

/// CONFIG's estimator_model.
enum class EstimatorModel : uint8_t {
  kBench = 0,     ///< bench_random_walk: the strap model and the human's motion (CONFIG's fields)
  kAgnostic = 1,  ///< agnostic: the calibrated robot dynamics (MODEL's fields), no strap model needed
};

/// Host -> board: the attachment-agnostic estimator's calibration (`lucid calibrate`'s
/// [calibration], agnostic_model.hpp). Taken like a CONFIG (DISABLED at zero force, checked
/// field by field); it is used by the next CONFIG with estimator_model = kAgnostic whose
/// model_crc names it (a lost or refused MODEL never lets a CONFIG run on an older one), and the
/// fingerprint in force then covers both (config_fingerprint()). No tare on the board.
struct ModelPayload {
  static constexpr FrameType kType = FrameType::kModel;
  static constexpr std::size_t kRegressionTerms = 11;  ///< agnostic::kRegressionTerms (static_asserted there)
  float effective_mass_kg = 0, viscous_n_s_per_m = 0, coulomb_n = 0, coulomb_velocity_m_per_s = 0;
  float force_offset_n = 0;
  float position_std_m = 0, velocity_std_m_per_s = 0, acceleration_std_m_per_s2 = 0;
  float strap_std_n = 0, regression_std_n = 0, acceleration_process_std_m_per_s2 = 0, force_jerk_std = 0;
  uint8_t strap_enabled = 0;
  float strap_stiffness_n_per_m = 0, strap_damping_n_s_per_m = 0, strap_offset_n = 0;
  uint8_t regression_enabled = 0, regression_replaces_dynamics = 0;
  float regression_coefficient[kRegressionTerms] = {};
  float regression_position_mean_m = 0, regression_position_scale_m = 0;
  float regression_position_min_m = 0, regression_position_max_m = 0;
  float output_lead_s = 0, session_offset_std_n = 0;
  uint8_t offset_tracking = 0;
  float interaction_mean_n = 0, interaction_noise_n2_s = 0, offset_max_n = 0, offset_forget_s = 0;
  float session_offset_dof = 0, interaction_noise_n2_s2 = 0, force_variance_scale = 0;
  template <class Self, class V>
  static constexpr void visit(Self& s, V& v) {
    v(s.effective_mass_kg), v(s.viscous_n_s_per_m), v(s.coulomb_n), v(s.coulomb_velocity_m_per_s);
    v(s.force_offset_n);
    v(s.position_std_m), v(s.velocity_std_m_per_s), v(s.acceleration_std_m_per_s2);
    v(s.strap_std_n), v(s.regression_std_n), v(s.acceleration_process_std_m_per_s2), v(s.force_jerk_std);
    v(s.strap_enabled), v(s.strap_stiffness_n_per_m), v(s.strap_damping_n_s_per_m), v(s.strap_offset_n);
    v(s.regression_enabled), v(s.regression_replaces_dynamics);
    for (auto& c : s.regression_coefficient) v(c);
    v(s.regression_position_mean_m), v(s.regression_position_scale_m);
    v(s.regression_position_min_m), v(s.regression_position_max_m);
    v(s.output_lead_s), v(s.session_offset_std_n);
    v(s.offset_tracking), v(s.interaction_mean_n), v(s.interaction_noise_n2_s), v(s.offset_max_n);
    v(s.offset_forget_s), v(s.session_offset_dof), v(s.interaction_noise_n2_s2), v(s.force_variance_scale);
  }
};

/// Host -> board, host-loop mode: the force for one tick.
struct HostCommandPayload {
  static constexpr FrameType kType = FrameType::kHostCommand;
  uint32_t session = 0;
  uint32_t tick = 0;  ///< the TELEMETRY seq this answers
  float f_cmd = 0;
  template <class Self, class V>
  static constexpr void visit(Self& s, V& v) {
    v(s.session), v(s.tick), v(s.f_cmd);
  }
};

/// Host -> board, processor in the loop: the sensor values of one tick.
struct PilSensorPayload {
  static constexpr FrameType kType = FrameType::kPilSensor;
  uint32_t tick = 0;
  SensorBlock sensor;
  template <class Self, class V>
  static constexpr void visit(Self& s, V& v) {
    v(s.tick);
    SensorBlock::visit(s.sensor, v);
  }
};

namespace detail {
struct SizeVisitor {
  std::size_t bytes = 0;
  template <class T>
  constexpr void operator()(const T&) {
    static_assert(std::is_arithmetic_v<T>, "a payload field is a fixed-size number");
    bytes += sizeof(T);
  }
};
struct WriteVisitor {
  SizedWireWriter& w;
  /// Only the field types below: a bool or int16_t field would otherwise promote to one of them
  /// and write more bytes than SizeVisitor counted (the writer has no bounds check).
  template <class T>
  void operator()(T) = delete;
  void operator()(uint8_t v) { w.u8(v); }
  void operator()(uint16_t v) { w.u16(v); }
  void operator()(uint32_t v) { w.u32(v); }
  void operator()(uint64_t v) { w.u64(v); }
  void operator()(int32_t v) { w.i32(v); }
  void operator()(float v) { w.f32(v); }
};
struct ReadVisitor {
  WireReader& r;
  void operator()(uint8_t& v) { v = r.u8(); }
  void operator()(uint16_t& v) { v = r.u16(); }
  void operator()(uint32_t& v) { v = r.u32(); }
  void operator()(uint64_t& v) { v = r.u64(); }
  void operator()(int32_t& v) { v = r.i32(); }
  void operator()(float& v) { v = r.f32(); }
};
}  // namespace detail

/// A payload's size on the wire: the sum of its fields.
template <class P>
constexpr std::size_t wire_size() {
  P p{};
  detail::SizeVisitor v;
  P::visit(p, v);
  return v.bytes;
}

static_assert(wire_size<SensorBlock>() == 36);
static_assert(wire_size<TelemetryPayload>() == 88);
static_assert(wire_size<StatusPayload>() == 149);
static_assert(wire_size<AckPayload>() == 10);
static_assert(wire_size<HeartbeatPayload>() == 12);
static_assert(wire_size<RequestPayload>() == 34);
static_assert(wire_size<ConfigPayload>() == 148);
static_assert(wire_size<ModelPayload>() == 160);
static_assert(wire_size<HostCommandPayload>() == 12);
static_assert(wire_size<PilSensorPayload>() == 40);
static_assert(wire_size<TelemetryPayload>() <= kMaxPayload && wire_size<ConfigPayload>() <= kMaxPayload &&
              wire_size<StatusPayload>() <= kMaxPayload && wire_size<ModelPayload>() <= kMaxPayload);

/// Encodes one frame of payload type P with `seq` into `out`, both delimiters included. Returns
/// the bytes written, or 0 when `capacity` is too small (kMaxWireSize always suffices).
template <class P>
std::size_t encode_frame(const P& payload, uint32_t seq, uint8_t* out, std::size_t capacity) {
  constexpr std::size_t kPayload = wire_size<P>();
  uint8_t raw[kHeaderSize + kPayload + kCrcSize];
  SizedWireWriter w(raw);  // exactly the fields written below: wire_size<P>() sums P::visit()'s
  w.u8(kProtocolVersion);
  w.u8(static_cast<uint8_t>(P::kType));
  w.u16(static_cast<uint16_t>(kPayload));
  w.u32(seq);
  detail::WriteVisitor visitor{w};
  P::visit(payload, visitor);
  w.u32(crc32c(raw, kHeaderSize + kPayload));
  if (capacity < 2) return 0;
  out[0] = 0U;
  const std::size_t n = cobs_encode(raw, sizeof raw, out + 1, capacity - 2);
  if (n == 0) return 0;
  out[n + 1] = 0U;
  return n + 2;
}

/// Continues a CRC-32C over a payload's wire bytes.
template <class P>
uint32_t payload_crc_update(uint32_t state, const P& payload) {
  uint8_t raw[wire_size<P>()];
  SizedWireWriter w(raw);
  detail::WriteVisitor visitor{w};
  P::visit(payload, visitor);
  return crc32c_update(state, raw, sizeof raw);
}

/// CRC-32C of a payload's wire bytes.
template <class P>
uint32_t payload_crc(const P& payload) {
  return crc32c_final(payload_crc_update(crc32c_init(), payload));
}

/// STATUS's config_fingerprint and the host's expectation: the CRC-32C of the CONFIG's wire
/// bytes, followed by the MODEL's when the CONFIG runs the agnostic estimator (`model`).
inline uint32_t config_fingerprint(const ConfigPayload& config, const ModelPayload& model) {
  uint32_t state = payload_crc_update(crc32c_init(), config);
  if (config.estimator_model == static_cast<uint8_t>(EstimatorModel::kAgnostic)) {
    state = payload_crc_update(state, model);
  }
  return crc32c_final(state);
}

struct FrameHeader {
  uint8_t version = 0;
  uint8_t type = 0;  ///< FrameType, as received (an unknown value stays what it was)
  uint16_t length = 0;
  uint32_t seq = 0;
};

enum class DecodeStatus : uint8_t {
  kNeedMore,    ///< no complete frame yet
  kFrame,       ///< a valid frame: header() and payload()
  kCobsError,   ///< the bytes between two delimiters are not COBS
  kCrcError,    ///< the CRC does not match
  kBadLength,   ///< shorter than a header and CRC, or the header's length disagrees
  kBadVersion,  ///< another protocol version (the CRC matched)
  kOverflow,    ///< more bytes without a delimiter than a frame can have: dropped up to the next one
};

/// Counters of a FrameDecoder since its start (each wraps at 2^32, as STATUS carries them).
struct DecodeCounters {
  uint32_t bytes = 0, frames = 0, cobs_errors = 0, crc_errors = 0, length_errors = 0, version_errors = 0;
  uint32_t overflows = 0;
};

/// Assembles frames from a byte stream, one byte at a time (an interrupt or a read loop may
/// feed it). After any damage it resynchronises at the next delimiter.
class FrameDecoder {
 public:
  /// `join_mid_stream`: the stream may already be running (a port just opened, a board just
  /// booted): the bytes before the first delimiter belong to a frame seen only in part, and are
  /// dropped without counting an error.
  explicit FrameDecoder(bool join_mid_stream = false) : dropping_(join_mid_stream) {}

  DecodeStatus push(uint8_t byte) {
    std::size_t taken = 0;
    return push(&byte, 1, taken);
  }

  /// The bytes of `data` up to the first that ends a frame (valid or not: a delimiter after
  /// bytes, or an overflow), or all `n`: `taken` receives how many were consumed, the result is
  /// the last one's status (kNeedMore when none ended a frame). The same as pushing them one by
  /// one, without a call per byte (the board takes ~80 bytes per tick this way).
  DecodeStatus push(const uint8_t* data, std::size_t n, std::size_t& taken) {
    // The state in locals: a byte stored into wire_ may alias any member, which would otherwise
    // be reloaded after every byte.
    std::size_t i = 0;
    std::size_t size = size_;
    bool dropping = dropping_;
    DecodeStatus status = DecodeStatus::kNeedMore;
    while (i < n && status == DecodeStatus::kNeedMore) {
      const uint8_t byte = data[i++];
      if (byte != 0U) {
        if (dropping) continue;
        if (size == sizeof wire_) {  // no delimiter where one must have been
          dropping = true;
          size = 0;
          ++counters_.overflows;
          status = DecodeStatus::kOverflow;
          continue;
        }
        wire_[size++] = byte;
        continue;
      }
      if (dropping) {
        dropping = false;
      } else if (size > 0) {  // back-to-back delimiters: every frame leads with one
        status = finish(size);
      }
      size = 0;
    }
    size_ = size;
    dropping_ = dropping;
    counters_.bytes += static_cast<uint32_t>(i);
    taken = i;
    return status;
  }

  /// True from a kFrame until the next push() that ends a frame (valid or not): only then do
  /// header() and payload() describe a frame.
  [[nodiscard]] bool has_frame() const { return has_frame_; }
  [[nodiscard]] const FrameHeader& header() const { return header_; }
  [[nodiscard]] const uint8_t* payload() const { return frame_ + kHeaderSize; }
  [[nodiscard]] std::size_t payload_size() const { return header_.length; }
  [[nodiscard]] const DecodeCounters& counters() const { return counters_; }

 private:
  DecodeStatus finish(std::size_t n) {
    has_frame_ = false;  // frame_ is overwritten below, valid or not
    header_ = FrameHeader{};
    std::size_t decoded = 0;
    if (cobs_decode(wire_, n, frame_, sizeof frame_, decoded) != CobsStatus::kOk) {
      ++counters_.cobs_errors;
      return DecodeStatus::kCobsError;
    }
    if (decoded < kHeaderSize + kCrcSize) {
      ++counters_.length_errors;
      return DecodeStatus::kBadLength;
    }
    WireReader crc_reader(frame_ + decoded - kCrcSize, kCrcSize);
    if (crc_reader.u32() != crc32c(frame_, decoded - kCrcSize)) {
      ++counters_.crc_errors;
      return DecodeStatus::kCrcError;
    }
    WireReader r(frame_, kHeaderSize);
    FrameHeader h;
    h.version = r.u8();
    h.type = r.u8();
    h.length = r.u16();
    h.seq = r.u32();
    if (h.version != kProtocolVersion) {
      ++counters_.version_errors;
      return DecodeStatus::kBadVersion;
    }
    if (static_cast<std::size_t>(h.length) != decoded - kHeaderSize - kCrcSize) {
      ++counters_.length_errors;
      return DecodeStatus::kBadLength;
    }
    header_ = h;
    has_frame_ = true;
    ++counters_.frames;
    return DecodeStatus::kFrame;
  }

  uint8_t wire_[kMaxWireSize - 2]{};
  uint8_t frame_[kMaxFrameSize]{};
  std::size_t size_ = 0;
  bool dropping_ = false;
  bool has_frame_ = false;
  FrameHeader header_{};
  DecodeCounters counters_{};
};

/// The payload of the decoder's last frame as P: false when the frame is of another type or its
/// payload does not have P's size (then `out` is unchanged).
template <class P>
bool decode_payload(const FrameDecoder& d, P& out) {
  if (!d.has_frame() || d.header().type != static_cast<uint8_t>(P::kType) || d.payload_size() != wire_size<P>()) {
    return false;
  }
  WireReader r(d.payload(), d.payload_size());
  P p{};
  detail::ReadVisitor visitor{r};
  P::visit(p, visitor);
  if (!r.ok()) return false;
  out = p;
  return true;
}

}  // namespace lucid::link
