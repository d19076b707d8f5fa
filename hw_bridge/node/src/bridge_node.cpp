// SPDX-License-Identifier: MIT
#include "lucid/hw_bridge/node/bridge_node.hpp"

#include <poll.h>
#include <spdlog/spdlog.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>

#include "lucid/controller/auth_refusal.hpp"
#include "lucid/controller/supervisor.hpp"

namespace lucid::hw_bridge {

static_assert(static_cast<int>(link::RequestAction::kArm) == controller_request_t::KIND_ARM);
static_assert(static_cast<int>(link::RequestAction::kRun) == controller_request_t::KIND_RUN);
static_assert(static_cast<int>(link::RequestAction::kDisarm) == controller_request_t::KIND_DISARM);
static_assert(static_cast<int>(link::RequestAction::kReset) == controller_request_t::KIND_RESET_FAULT);
static_assert(static_cast<int>(link::RequestAction::kSetGains) == controller_request_t::KIND_SET_GAINS);
static_assert(static_cast<int>(link::RequestAction::kSetForceTarget) == controller_request_t::KIND_SET_FORCE_TARGET);

namespace {

using link::widen;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t kMaxSessionsRemembered = 64;
constexpr int kConfigAttempts = 3;
constexpr int64_t kConfigRetryUs = 500000;

/// A 32-bit counter continued past its wraps: the int64 value nearest to `last` with `bits`.
int64_t unwrap32(uint32_t bits, int64_t last) {
  const auto delta = static_cast<int32_t>(bits - static_cast<uint32_t>(last));
  return last + delta;
}

}  // namespace

const char* to_string(LinkState s) {
  switch (s) {
    case LinkState::kDisconnected:
      return "DISCONNECTED";
    case LinkState::kConnecting:
      return "CONNECTING";
    case LinkState::kConfiguring:
      return "CONFIGURING";
    case LinkState::kReady:
      return "READY";
    case LinkState::kRefused:
      return "REFUSED";
  }
  return "?";
}

const char* to_string(link::AckReason r) {
  switch (r) {
    case link::AckReason::kOk:
      return "accepted";
    case link::AckReason::kBadPayload:
      return "the payload does not have its type's size";
    case link::AckReason::kUnknownType:
      return "a frame type the board does not take";
    case link::AckReason::kOutOfRange:
      return "a value outside its allowed range";
    case link::AckReason::kNonFinite:
      return "a NaN or infinite value";
    case link::AckReason::kUnstable:
      return "the closed loop fails the stability check";
    case link::AckReason::kWrongSession:
      return "not the board's live session (no recent heartbeat)";
    case link::AckReason::kWrongState:
      return "not in this state (CONFIG only while DISABLED at zero force: disarm, or reset the fault)";
    case link::AckReason::kWrongMode:
      return "not in this loop mode";
    case link::AckReason::kRefused:
      return "refused by the board's supervisor";
    case link::AckReason::kNoConfig:
      return "the board has no configuration yet";
    case link::AckReason::kRateLimited:
      return "too many requests: the board's rate limit";
    case link::AckReason::kNoModel:
      return "no MODEL for the agnostic estimator";
  }
  return "unknown reason";
}

BridgeNode::BridgeNode(const SystemConfig& config, Bus& bus, const Channels& channels, const BridgeOptions& options)
    : config_(config),
      bus_(bus),
      channels_(channels),
      options_(options),
      estimate_channel_(options.estimate_channel.empty() ? channels.estimate() : options.estimate_channel),
      payload_(config_payload(config)),
      model_(payload_.estimator_model == static_cast<uint8_t>(link::EstimatorModel::kAgnostic) ? model_payload(config)
                                                                                               : link::ModelPayload{}),
      fingerprint_(link::config_fingerprint(payload_, model_)),
      autostart_fingerprint_(payload_.autostart != 0U ? fingerprint_ : 0U),
      source_id_(new_random_id()),
      start_wall_us_(bus.wall_us()),
      rx_(4096),
      backoff_s_(options.backoff_min_s),
      heartbeat_period_us_(std::max<int64_t>(1000, seconds_to_us(config.board.heartbeat_timeout_s / 4.0))),
      rtt_us_(kNaN),
      limiter_(config.controller.request_rate_hz, config.controller.request_burst),
      refusal_limiter_(config.controller.request_rate_hz, config.controller.request_burst),
      auth_(options.key, config.controller.require_auth,
            static_cast<int64_t>(config.controller.request_max_age_s * 1e6), start_wall_us_) {
  tx_.reserve(tx_limit_);
  // The link timeout must outlast the board's slowest frame, or the bridge reconnects forever.
  const double telemetry_period_s = static_cast<double>(payload_.telemetry_decimation) / config.loop.rate_hz;
  const double slowest_s = std::min(telemetry_period_s, 1.0 / config.board.status_rate_hz);
  if (options_.link_timeout_s < 2.0 * slowest_s) {
    throw ConfigError(
        fmt::format("--link-timeout {} s is shorter than twice the board's frame period ({} s, from "
                    "board.telemetry_decimation and board.status_rate_hz): raise it",
                    options_.link_timeout_s, slowest_s));
  }
  // A serial line has a budget (docs/link-budget.md); a pty or a USB CDC device ignores the rate.
  const double wire_bytes_per_s =
      static_cast<double>(link::wire_frame_size(link::wire_size<link::TelemetryPayload>())) / telemetry_period_s;
  const double load = wire_bytes_per_s * 10.0 / static_cast<double>(options_.baud);
  if (load > 0.8) {
    spdlog::warn(
        "at {} baud, TELEMETRY every {} tick(s) needs {:.0f} % of the line: on a real UART raise --baud or "
        "board.telemetry_decimation (docs/link-budget.md); a pty or USB CDC device ignores the rate",
        options_.baud, payload_.telemetry_decimation, 100.0 * load);
  }
  bus_.subscribe<controller_request_t>(channels_.controller_request(),
                                       [this](const controller_request_t& r) { on_request(r); });
  if (!board_loop())
    bus_.subscribe<actuator_cmd_t>(channels_.command(), [this](const actuator_cmd_t& c) { on_command(c); });
  if (options_.pil) {
    if (!board_loop())
      throw ConfigError("--pil needs board.loop = \"board\": the board computes on the plant's samples");
    bus_.subscribe<sensor_sample_t>(channels_.pil_sensor(), [this](const sensor_sample_t& m) { on_pil_sample(m); });
  }
  if (!options_.capture_dir.empty()) {
    const auto open = [&](const char* name) {
      const std::string path = options_.capture_dir + "/" + name;
      std::FILE* f = std::fopen(path.c_str(), "wb");
      if (f == nullptr) throw ConfigError("--capture: cannot write " + path + ": " + std::strerror(errno));
      return std::unique_ptr<std::FILE, FileCloser>(f);
    };
    capture_tx_ = open("host_to_board.bin");
    capture_rx_ = open("board_to_host.bin");
  }
  spdlog::info("{} at {} baud, {} loop; CONFIG fingerprint {:08x}; publishing on {}", options_.device, options_.baud,
               board_loop() ? "board" : "host", fingerprint_, bus_.url());
}

void BridgeNode::FileCloser::operator()(std::FILE* f) const {
  if (std::fclose(f) != 0) spdlog::error("--capture: writing the capture failed: {}", std::strerror(errno));
}

void BridgeNode::capture(std::FILE* f, const uint8_t* bytes, std::size_t n) {
  if (f == nullptr || n == 0) return;
  if (std::fwrite(bytes, 1, n, f) != n) spdlog::error("--capture: write failed: {}", std::strerror(errno));
}

void BridgeNode::on_pil_sample(const sensor_sample_t& m) {
  if (state_ != LinkState::kReady || !port_.is_open()) {
    ++pil_dropped_;  // the plant resends its first sample until a command answers it
    return;
  }
  if (m.stream_id == plant_stream_ && m.seq <= last_pil_seq_) {
    // A lockstep resend (the plant waited past its retry time). Answered again if the board
    // has answered it; else sent again, since the first may be lost (the board drops a sample
    // it has already computed on, so it never ticks twice on one).
    ++pil_resends_;
    if (m.seq == last_pil_answer_ && have_pil_command_) {
      bus_.publish(channels_.pil_command(), last_pil_command_);
      return;
    }
    if (m.seq < last_pil_seq_) return;  // older than the newest sent: the plant has moved on
    // Sent again only when the first copy has had time to be answered: a board that is merely
    // slow (QEMU's USART) would otherwise get every sample twice, and the link slows further.
    if (bus_.now_us() - last_pil_sent_us_ < kPilResendUs) return;
  }
  last_pil_sent_us_ = bus_.now_us();
  if (m.stream_id != plant_stream_) last_pil_answer_ = -1;  // a new plant
  link::PilSensorPayload p{};
  p.tick = static_cast<uint32_t>(m.seq);
  p.sensor.x_r = static_cast<float>(m.x_r);
  p.sensor.xd_r = static_cast<float>(m.xd_r);
  p.sensor.xdd_r = static_cast<float>(m.xdd_r);
  p.sensor.f_r = static_cast<float>(m.f_r);
  p.sensor.x_h = static_cast<float>(m.x_h);
  p.sensor.xd_h = static_cast<float>(m.xd_h);
  p.sensor.xdd_h = static_cast<float>(m.xdd_h);
  p.sensor.f_i = static_cast<float>(m.f_i);
  p.sensor.valid = static_cast<uint16_t>(m.valid);
  p.sensor.fresh = static_cast<uint16_t>(m.fresh);
  plant_stream_ = m.stream_id;
  last_pil_seq_ = m.seq;
  ++pil_forwarded_;
  send(p);
}

void BridgeNode::set_state(LinkState s, const std::string& text) {
  if (s == state_ && text == state_text_) return;
  const bool bad = s == LinkState::kRefused || s == LinkState::kDisconnected;
  if (bad) {
    spdlog::warn("link {}: {}", to_string(s), text);
  } else {
    spdlog::info("link {}: {}", to_string(s), text);
  }
  state_ = s;
  state_text_ = text;
  next_status_us_ = 0;  // publish the change at once
}

void BridgeNode::refuse(Refusal why, const std::string& text) {
  refusal_ = why;
  if (why == Refusal::kBoardState) drop_autostart("the board was armed or faulted");
  set_state(LinkState::kRefused, text);
}

void BridgeNode::drop_autostart(const char* why) {
  if (payload_.autostart == 0U) return;
  payload_.autostart = 0;
  fingerprint_ = link::config_fingerprint(payload_, model_);
  spdlog::info("{}: CONFIGs from now on carry no autostart (CONFIG {:08x}): arming takes a request", why, fingerprint_);
}

void BridgeNode::expire_pending(int64_t now) {
  while (!pending_.empty() && pending_.front().deadline_us <= now) {
    const Pending p = pending_.front();
    pending_.pop_front();
    answer(p, false, controller_status_t::REFUSAL_BAD_VALUE, "no answer from the board within 1 s (link lost or busy)");
  }
}

void BridgeNode::open_device(int64_t now) {
  std::string error;
  if (!port_.open(options_.device, options_.baud, error)) {
    next_open_us_ = now + seconds_to_us(backoff_s_);
    const std::string text = error + "; retrying in " + fmt::format("{:.2g}", backoff_s_) + " s";
    backoff_s_ = std::min(options_.backoff_max_s, backoff_s_ * 2.0);
    if (state_ != LinkState::kDisconnected || state_text_.rfind(error, 0) != 0)
      set_state(LinkState::kDisconnected, text);
    return;
  }
  opened_us_ = now;
  heard_since_open_ = false;
  last_rx_us_ = now;
  decoder_ = link::FrameDecoder{/*join_mid_stream=*/true};
  rx_at_ = rx_len_ = 0;
  tx_.clear();
  session_ = static_cast<uint32_t>(new_random_id()) | 1U;  // a fresh link session, nonzero
  have_board_status_ = false;
  config_sent_us_ = -1;
  config_attempts_ = 0;
  refusal_ = Refusal::kNone;
  counting_gaps_ = false;
  next_heartbeat_us_ = now;
  if (ever_connected_) ++reconnects_;
  ever_connected_ = true;
  set_state(LinkState::kConnecting, "device open, waiting for the board's STATUS");
}

void BridgeNode::lose_link(int64_t now, const std::string& why) {
  const link::DecodeCounters& d = decoder_.counters();
  counted_.bytes += d.bytes;
  counted_.frames += d.frames;
  counted_.cobs_errors += d.cobs_errors;
  counted_.crc_errors += d.crc_errors;
  counted_.length_errors += d.length_errors;
  counted_.version_errors += d.version_errors;
  counted_.overflows += d.overflows;
  decoder_ = link::FrameDecoder{/*join_mid_stream=*/true};
  rx_at_ = rx_len_ = 0;
  port_.close();
  lost_us_ = now;
  next_open_us_ = now + seconds_to_us(backoff_s_);
  // Pending requests will never be answered by this board connection.
  for (const Pending& p : pending_) answer(p, false, controller_status_t::REFUSAL_BAD_VALUE, "board link lost: " + why);
  pending_.clear();
  set_state(LinkState::kDisconnected, why);
}

template <class P>
void BridgeNode::send(const P& payload) {
  if (!port_.is_open()) return;
  uint8_t wire[link::kMaxWireSize];
  const std::size_t n = link::encode_frame(payload, ++tx_seq_, wire, sizeof wire);
  if (tx_.size() + n > tx_limit_) {
    ++tx_dropped_;  // the board does not read: the link will time out
    return;
  }
  tx_.insert(tx_.end(), wire, wire + n);
  flush_tx();
}

void BridgeNode::flush_tx() {
  while (!tx_.empty() && port_.is_open()) {
    const SerialPort::Result r = port_.write(tx_.data(), tx_.size());
    if (r.io == SerialPort::Io::kGone) {
      lose_link(bus_.now_us(), "device gone (write failed)");
      return;
    }
    if (r.io == SerialPort::Io::kWouldBlock || r.bytes == 0) return;
    tx_bytes_ += static_cast<int64_t>(r.bytes);
    capture(capture_tx_.get(), tx_.data(), r.bytes);
    tx_.erase(tx_.begin(), tx_.begin() + static_cast<std::ptrdiff_t>(r.bytes));
  }
}

void BridgeNode::poll_once(int64_t timeout_us) {
  int64_t now = bus_.now_us();
  if (!port_.is_open() && now >= next_open_us_) open_device(now);
  pollfd fds[2]{};
  int n = 0;
  const int device = port_.fd();
  if (device >= 0) {
    fds[n].fd = device;
    fds[n].events = static_cast<short>(POLLIN | (tx_.empty() ? 0 : POLLOUT));
    ++n;
  }
  const int lcm_fd = bus_.fileno();
  if (lcm_fd >= 0) {
    fds[n].fd = lcm_fd;
    fds[n].events = POLLIN;
    ++n;
  }
  int64_t wait_us = std::max<int64_t>(0, timeout_us);
  if (port_.is_open()) wait_us = std::min(wait_us, std::max<int64_t>(0, next_heartbeat_us_ - now));
  if (rx_at_ < rx_len_) wait_us = 0;  // bytes read and not decoded yet: no waiting
  if (lcm_fd >= 0 || device >= 0) {
    (void)::poll(fds, static_cast<nfds_t>(n), static_cast<int>((wait_us + 999) / 1000));
    bus_.handle_for(0);
  } else {
    bus_.handle_for(wait_us);  // a fake bus: its clock moves
  }
  now = bus_.now_us();
  if (port_.is_open()) {
    read_device(now);
    now = bus_.now_us();  // reading took up to kReadBudgetUs: the heartbeat may be due
  }
  if (port_.is_open()) {
    flush_tx();
    const link::DecodeCounters& dc = decoder_.counters();
    if (state_ == LinkState::kConnecting && dc.version_errors >= 3 && !heard_since_open_) {
      refuse(Refusal::kBuild, fmt::format("the board speaks another link protocol: {} frames with a valid CRC and "
                                          "a version other than {} (update its firmware or this bridge)",
                                          dc.version_errors, link::kProtocolVersion));
    }
    const int64_t silent_us = now - last_rx_us_;
    if (silent_us > seconds_to_us(options_.link_timeout_s) && state_ != LinkState::kRefused) {
      lose_link(now, fmt::format("the board was silent for {:.3f} s", static_cast<double>(silent_us) * 1e-6));
    }
  }
  if (port_.is_open() && now >= next_heartbeat_us_) {
    link::HeartbeatPayload h{};
    h.session = session_;
    h.host_time_us = static_cast<uint64_t>(now);
    send(h);
    next_heartbeat_us_ = now + heartbeat_period_us_;
  }
  expire_pending(now);
  if (state_ == LinkState::kConfiguring && config_sent_us_ >= 0 && now - config_sent_us_ > kConfigRetryUs) {
    if (config_attempts_ >= kConfigAttempts) {
      refuse(Refusal::kConfig, fmt::format("the board did not take the CONFIG in {} attempts", kConfigAttempts));
    } else {
      send_config(now);
    }
  }
  if (now >= next_status_us_) {
    publish_bridge_status(now);
    if (board_loop() && have_board_status_) publish_controller_status(now);
    next_status_us_ = now + seconds_to_us(options_.status_period_s);
  }
}

void BridgeNode::run(const std::function<bool()>& stop, int64_t wait_us) {
  while (!stop()) {
    poll_once(wait_us);
    bus_.report_errors(bus_.now_us());
  }
  publish_bridge_status(bus_.now_us());
}

void BridgeNode::read_device(int64_t now) {
  // A bridge behind the board's stream (a starved host) finds the device readable after every
  // read: decoding ends at the budget or the heartbeat, whichever is first, not when the backlog
  // is gone (which a board streaming faster than the bridge decodes never is). What was read and
  // not decoded waits in rx_ for the next pass.
  const int64_t until = std::min(now + kReadBudgetUs, next_heartbeat_us_);
  for (int chunk = 0; chunk < 64 && port_.is_open(); ++chunk) {
    if (rx_at_ == rx_len_) {
      const SerialPort::Result r = port_.read(rx_.data(), rx_.size());
      if (r.io == SerialPort::Io::kGone) {
        lose_link(now, "device gone (unplugged, or the emulator stopped)");
        return;
      }
      if (r.bytes == 0) return;
      rx_at_ = 0;
      rx_len_ = r.bytes;
      rx_bytes_ += static_cast<int64_t>(r.bytes);
      capture(capture_rx_.get(), rx_.data(), r.bytes);
    }
    while (rx_at_ < rx_len_) {  // up to each frame's end at a time
      std::size_t taken = 0;
      const link::DecodeStatus status = decoder_.push(rx_.data() + rx_at_, rx_len_ - rx_at_, taken);
      rx_at_ += taken;
      if (status == link::DecodeStatus::kNeedMore) continue;
      if (status == link::DecodeStatus::kFrame) on_frame(now);  // or garbage ended: it counts time too
      if (!port_.is_open()) return;
      now = bus_.now_us();
      if (now >= until) return;
    }
  }
}

void BridgeNode::on_frame(int64_t now) {
  if (lost_us_ >= 0) {
    last_outage_s_ = static_cast<double>(now - lost_us_) * 1e-6;
    disconnected_s_ += last_outage_s_;
    lost_us_ = -1;
    spdlog::info("board link back after {:.3f} s", last_outage_s_);
  }
  last_rx_us_ = now;
  if (!heard_since_open_) {
    heard_since_open_ = true;
    backoff_s_ = options_.backoff_min_s;  // a board that answers: the next loss starts the backoff anew
  }
  link::TelemetryPayload t{};
  link::StatusPayload s{};
  link::AckPayload a{};
  if (link::decode_payload(decoder_, t)) {
    on_telemetry(t, decoder_.header().seq, now);
  } else if (link::decode_payload(decoder_, s)) {
    on_status(s, now);
  } else if (link::decode_payload(decoder_, a)) {
    on_ack(a);
  } else {
    spdlog::warn("board sent frame type {} of {} bytes: not a board frame of protocol {}", decoder_.header().type,
                 decoder_.payload_size(), link::kProtocolVersion);
  }
}

void BridgeNode::on_telemetry(const link::TelemetryPayload& t, uint32_t seq_bits, int64_t now) {
  if (t.stream_id != board_stream_) {
    if (board_stream_ != 0U) {
      spdlog::warn("the board restarted (stream {:08x} -> {:08x}): handshake again", board_stream_, t.stream_id);
      drop_autostart("the board restarted");
      // A restarted board holds no CONFIG: handshake again (a wrong firmware build stays refused).
      if (state_ == LinkState::kReady || (state_ == LinkState::kRefused && refusal_ != Refusal::kBuild)) {
        refusal_ = Refusal::kNone;
        config_attempts_ = 0;
        set_state(LinkState::kConnecting, "the board restarted");
      }
    }
    board_stream_ = t.stream_id;
    have_seq_ = false;
    have_time_ = false;
  }
  int64_t seq = have_seq_ ? unwrap32(seq_bits, last_seq_) : static_cast<int64_t>(seq_bits);
  if (have_seq_) {
    if (seq <= last_seq_) return;  // repeated or out of order: never published twice
    // Counted while READY only: before, the board sends at its unconfigured rate; an outage is
    // counted as what it is (reconnects, last_outage_s), not as lost frames.
    const int64_t step = std::max<int64_t>(1, payload_.telemetry_decimation);
    if (counting_gaps_ && state_ == LinkState::kReady) seq_gaps_ += std::max<int64_t>(0, (seq - last_seq_) / step - 1);
  }
  counting_gaps_ = state_ == LinkState::kReady;
  have_seq_ = true;
  last_seq_ = seq;
  ++telemetry_;
  const int64_t board_us = have_time_ ? unwrap32(t.sample_time_us, last_board_us_) : t.sample_time_us;
  if (!have_time_) time_offset_us_ = bus_.wall_us() - board_us;
  have_time_ = true;
  last_board_us_ = board_us;
  const int64_t wall = bus_.wall_us();
  const int64_t sample_utime = time_offset_us_ + board_us;
  const auto stream = static_cast<int64_t>(t.stream_id);
  int64_t pil_seq = -1;
  if (options_.pil) {
    // The plant's seq this tick computed on; a tick on a held sample (no new one arrived) is the
    // board's business, not a new sample's answer.
    if (last_pil_seq_ < 0) return;
    pil_seq = unwrap32(t.pil_tick, last_pil_seq_);
    if (pil_seq <= last_pil_answer_ || pil_seq > last_pil_seq_) return;
    last_pil_answer_ = pil_seq;
    ++pil_answered_;
    seq = pil_seq;
  }

  sensor_sample_t s{};
  s.utime = wall;
  s.sample_utime = sample_utime;
  s.seq = seq;
  s.stream_id = stream;
  s.x_r = widen(t.sensor.x_r);
  s.xd_r = widen(t.sensor.xd_r);
  s.xdd_r = widen(t.sensor.xdd_r);
  s.f_r = widen(t.sensor.f_r);
  s.x_h = widen(t.sensor.x_h);
  s.xd_h = widen(t.sensor.xd_h);
  s.xdd_h = widen(t.sensor.xdd_h);
  s.f_i = widen(t.sensor.f_i);
  s.valid = t.sensor.valid;
  s.fresh = t.sensor.fresh;
  s.drive = (t.flags & link::telemetry_flag::kCommandTimeout) != 0U ? sensor_sample_t::DRIVE_TIMEOUT : 0;
  bus_.publish(channels_.sensor(), s);

  if (options_.publish_estimate) {
    estimate_t e{};
    e.utime = wall;
    e.sample_utime = sample_utime;
    e.seq = seq;
    e.stream_id = stream;
    e.source_id = source_id_;
    e.f_i = widen(t.f_i);
    e.fd_i = widen(t.fd_i);
    e.f_h = kNaN;  // not on the link
    e.var_f_i = widen(t.var_f_i);
    e.xd_r = widen(t.xd_r);
    e.xdd_r = widen(t.xdd_r);
    e.xd_h = widen(t.xd_h);
    e.xdd_h = widen(t.xdd_h);
    e.model = estimate_t::MODEL_BENCH_RANDOM_WALK;
    e.state_len = 0;
    e.status = t.estimate_status;
    bus_.publish(estimate_channel_, e);
  }
  if (board_loop()) {
    actuator_cmd_t c{};
    c.utime = wall;
    c.sample_utime = sample_utime;
    c.seq = seq;
    c.stream_id = stream;
    c.source_id = source_id_;
    c.f_r = widen(t.f_cmd);
    c.f_ff = c.f_fb_acc = c.f_fb_force = c.f_unlimited = kNaN;  // the terms stay on the board
    c.mode = static_cast<int8_t>(t.mode);
    c.flags = t.flags & link::telemetry_flag::kControllerFlags;
    if ((t.flags & controller::flag::kSaturated) != 0U) ++saturated_;
    bus_.publish(channels_.command(), c);
    if (options_.pil) {
      c.stream_id = plant_stream_;  // the plant's drive takes only commands for its own stream
      bus_.publish(channels_.pil_command(), c);
      last_pil_command_ = c;
      have_pil_command_ = true;
    }
  }
  if (static_cast<int8_t>(t.mode) != last_mode_) {
    if (last_mode_ >= 0) ++transitions_;
    last_mode_ = static_cast<int8_t>(t.mode);
    board_.mode = t.mode;
    board_.faults = t.fault_bits;
    if (board_loop() && have_board_status_) publish_controller_status(now);
  }
}

void BridgeNode::send_config(int64_t now) {
  if (payload_.estimator_model == static_cast<uint8_t>(link::EstimatorModel::kAgnostic)) {
    send(model_);  // the board takes frames in order: the CONFIG after it uses it
    model_seq_ = tx_seq_;
  }
  send(payload_);
  config_seq_ = tx_seq_;
  config_sent_us_ = now;
  ++config_attempts_;
  set_state(LinkState::kConfiguring, fmt::format("CONFIG {:08x} sent (attempt {})", fingerprint_, config_attempts_));
}

void BridgeNode::on_status(const link::StatusPayload& s, int64_t now) {
  board_ = s;
  have_board_status_ = true;
  if (s.heartbeat_echo_us != 0U && static_cast<int64_t>(s.heartbeat_echo_us) <= now) {
    // The heartbeat waited heartbeat_age_us on the board for this STATUS: not link time.
    const int64_t rtt = now - static_cast<int64_t>(s.heartbeat_echo_us) - static_cast<int64_t>(s.heartbeat_age_us);
    if (rtt >= 0) rtt_us_ = static_cast<double>(rtt);
  }
  if (s.session != session_) return;  // the board has not heard this session yet
  if (options_.expect_build != 0U && s.firmware_build != options_.expect_build) {
    refuse(Refusal::kBuild, fmt::format("the board runs firmware build {:08x}, expected {:08x} (--expect-build)",
                                        s.firmware_build, options_.expect_build));
    return;
  }
  if (options_.pil != (s.pil != 0U)) {
    refuse(Refusal::kBuild, options_.pil
                                ? "--pil, but the board reads its own sensors (not a processor-in-the-loop build)"
                                : "the board is a processor-in-the-loop build (its sensors come over the link): "
                                  "run the bridge with --pil");
    return;
  }
  // The autostart is for a board this bridge finds without a CONFIG: one holding another (an
  // earlier bridge's, after a reset) or this one's in force gets no autostart from now on.
  if (s.config_fingerprint != 0U && s.config_fingerprint != autostart_fingerprint_) {
    drop_autostart("the board holds another CONFIG");
  }
  if (state_ == LinkState::kRefused && refusal_ != Refusal::kBoardState) return;
  if (state_ == LinkState::kRefused) {
    // Refused because the board was armed or faulted: once it is DISABLED with no fault, again.
    const bool idle = s.mode == static_cast<uint8_t>(controller::Mode::kDisabled) && s.faults == 0U;
    if (!idle && !ours(s.config_fingerprint)) return;
    refusal_ = Refusal::kNone;
    config_attempts_ = 0;
    set_state(LinkState::kConnecting, "the board is idle: sending the CONFIG again");
  }
  if (ours(s.config_fingerprint)) {
    if (state_ != LinkState::kReady) {
      set_state(LinkState::kReady, fmt::format("board build {:08x}, stream {:08x}, CONFIG {:08x} in force",
                                               s.firmware_build, s.stream_id, s.config_fingerprint));
    }
    drop_autostart("the CONFIG is in force");  // the launch's autostart: a board that restarts later must not arm
    return;
  }
  if (state_ == LinkState::kReady) {
    set_state(LinkState::kConnecting, "the board no longer holds this bridge's CONFIG");
  }
  if (state_ == LinkState::kConnecting) send_config(now);
}

void BridgeNode::on_ack(const link::AckPayload& a) {
  const auto reason = static_cast<link::AckReason>(a.reason);
  if (a.acked_type == static_cast<uint8_t>(link::FrameType::kModel)) {
    if (a.acked_seq != model_seq_ || reason == link::AckReason::kOk) return;
    if (reason == link::AckReason::kRateLimited || reason == link::AckReason::kWrongSession) {
      last_nack_ = std::string("MODEL: ") + to_string(reason) + " (sent again)";
      return;  // transient: the retry sends MODEL and CONFIG again
    }
    std::string why = to_string(reason);
    if (reason == link::AckReason::kOutOfRange || reason == link::AckReason::kNonFinite) {
      why += fmt::format(": field {} ({})", a.detail, model_field_key(a.detail));
    }
    last_nack_ = "MODEL: " + why;
    refuse(reason == link::AckReason::kWrongState ? Refusal::kBoardState : Refusal::kConfig,
           "the board refused the MODEL: " + why);
    return;
  }
  if (a.acked_type == static_cast<uint8_t>(link::FrameType::kConfig)) {
    if (a.acked_seq != config_seq_) return;      // the answer to an older CONFIG
    if (reason == link::AckReason::kOk) return;  // READY once STATUS shows the fingerprint
    if (reason == link::AckReason::kNoModel && state_ == LinkState::kRefused) return;  // the MODEL's NACK said why
    if (reason == link::AckReason::kRateLimited || reason == link::AckReason::kWrongSession ||
        reason == link::AckReason::kNoModel) {  // no MODEL: it was lost on the way; both are sent again
      last_nack_ = std::string("CONFIG: ") + to_string(reason) + " (sent again)";
      return;  // transient: the retry timer sends it again
    }
    std::string why = to_string(reason);
    if (reason == link::AckReason::kOutOfRange || reason == link::AckReason::kNonFinite) {
      why += fmt::format(": field {} ({})", a.detail, config_field_key(a.detail));
    } else if (reason == link::AckReason::kUnstable) {
      why += fmt::format(" in mode {}", controller::to_string(static_cast<controller::Mode>(a.detail - 100)));
    }
    last_nack_ = "CONFIG: " + why;
    refuse(reason == link::AckReason::kWrongState ? Refusal::kBoardState : Refusal::kConfig,
           "the board refused the CONFIG: " + why);
    return;
  }
  if (a.acked_type == static_cast<uint8_t>(link::FrameType::kRequest)) {
    const auto it =
        std::find_if(pending_.begin(), pending_.end(), [&](const Pending& p) { return p.frame_seq == a.acked_seq; });
    if (it == pending_.end()) return;
    const Pending p = *it;
    pending_.erase(it);
    if (reason == link::AckReason::kOk) {
      if (p.kind == controller_request_t::KIND_ARM) owner_session_id_ = p.session_id;
      if (p.kind == controller_request_t::KIND_DISARM || p.kind == controller_request_t::KIND_RESET_FAULT) {
        owner_session_id_ = 0;
      }
      answer(p, true, controller_status_t::REFUSAL_NONE, "accepted");
      return;
    }
    if (reason == link::AckReason::kRefused) {
      const auto why = static_cast<controller::Refusal>(a.detail);
      answer(p, false, static_cast<int8_t>(a.detail), std::string("board: ") + controller::to_string(why));
    } else {
      const int8_t code = reason == link::AckReason::kRateLimited ? controller_status_t::REFUSAL_RATE_LIMITED
                                                                  : controller_status_t::REFUSAL_BAD_VALUE;
      answer(p, false, code, std::string("board: ") + to_string(reason));
    }
    return;
  }
  last_nack_ = fmt::format("frame type {} seq {}: {}", a.acked_type, a.acked_seq, to_string(reason));
  spdlog::warn("board NACK: {}", last_nack_);
}

void BridgeNode::answer(const controller_request_t& r, bool accepted, int8_t refusal, const std::string& text) {
  answer(Pending{0, r.request_id, r.session_id, r.kind, 0}, accepted, refusal, text);
}

void BridgeNode::answer(const Pending& p, bool accepted, int8_t refusal, const std::string& text) {
  if (!accepted) {
    ++requests_refused_;
    last_nack_ = "request " + std::to_string(p.request_id) + ": " + text;
  }
  answer_.request_id = p.request_id;
  answer_.request_session = p.session_id;
  answer_.accepted = accepted;
  answer_.refusal = refusal;
  answer_.refusal_text = text;
  if (board_loop()) {
    publish_controller_status(bus_.now_us());
  } else if (!accepted) {
    spdlog::warn("request {} of session {} not forwarded to the board: {}", p.request_id, p.session_id, text);
  }
}

void BridgeNode::on_request(const controller_request_t& r) {
  const int64_t wall = bus_.wall_us();
  // Authenticated first, so the owner's disarm below cannot be forged to skip the rate limit.
  const AuthVerdict verdict = auth_.check(channels_.controller_request(), r, wall);
  // As lucid-controller: the owner's disarm (or anyone's while nobody owns the board) is never
  // rate limited, so a flood of other requests cannot keep the force up.
  const bool owners_disarm = verdict == AuthVerdict::kOk && r.kind == controller_request_t::KIND_DISARM &&
                             (owner_session_id_ == 0 || r.session_id == owner_session_id_);
  if (verdict != AuthVerdict::kOk) {
    // A budget of its own, so a stranger's flood does not use up the operators' requests.
    if (refusal_limiter_.allow(bus_.now_us())) {
      controller_request_t unproven = r;
      if (is_unauthenticated(verdict)) unproven.session_id = 0;  // not the session it claims: no answer to it
      answer(unproven, false, static_cast<int8_t>(controller::refusal_of(verdict)),
             auth_.explain(verdict, r.session_id, r.utime, r.auth_counter, wall));
    }
    return;
  }
  if (!owners_disarm && !limiter_.allow(bus_.now_us())) {
    answer(r, false, controller_status_t::REFUSAL_RATE_LIMITED, "too many requests: the bridge's rate limit");
    return;
  }
  if (r.session_id == 0) {
    answer(r, false, controller_status_t::REFUSAL_BAD_VALUE, "session_id 0: a request names its client");
    return;
  }
  auto it = last_request_id_.find(r.session_id);
  if (it != last_request_id_.end() && r.request_id <= it->second) {
    answer(
        r, false, controller_status_t::REFUSAL_BAD_VALUE,
        fmt::format("request_id {} is not after {} of this session: a repeat or a replay", r.request_id, it->second));
    return;
  }
  if (r.kind < controller_request_t::KIND_ARM || r.kind > controller_request_t::KIND_SET_FORCE_TARGET) {
    answer(r, false, controller_status_t::REFUSAL_BAD_VALUE, fmt::format("kind {}: allowed 1..6", r.kind));
    return;
  }
  // Disarm and fault reset (toward zero force) need only a board that knows this session;
  // everything else the handshake.
  const bool toward_zero =
      r.kind == controller_request_t::KIND_RESET_FAULT || r.kind == controller_request_t::KIND_DISARM;
  const bool session_known = port_.is_open() && have_board_status_ && board_.session == session_;
  if (!(state_ == LinkState::kReady || (toward_zero && session_known))) {
    answer(r, false, controller_status_t::REFUSAL_BAD_VALUE,
           std::string("board link ") + to_string(state_) + ": " + state_text_);
    return;
  }
  if (last_request_id_.size() >= kMaxSessionsRemembered && it == last_request_id_.end()) {
    last_request_id_.erase(last_request_id_.begin());
  }
  last_request_id_[r.session_id] = r.request_id;
  link::RequestPayload p{};
  p.session = session_;
  const auto low = static_cast<uint32_t>(static_cast<uint64_t>(r.session_id));
  p.client_session = low != 0U ? low : static_cast<uint32_t>(static_cast<uint64_t>(r.session_id) >> 32U);
  p.action = static_cast<uint8_t>(r.kind);
  p.mode = static_cast<uint8_t>(r.mode);
  p.f_des = static_cast<float>(r.f_des_n);
  p.robot_mass_kg = static_cast<float>(r.robot_mass_kg);
  p.kp_acc_kg = static_cast<float>(r.kp_acc_kg);
  p.ki_acc_n_s_per_m = static_cast<float>(r.ki_acc_n_s_per_m);
  p.kp_force = static_cast<float>(r.kp_force);
  p.kd_force_s = static_cast<float>(r.kd_force_s);
  if (pending_.size() >= 64) {
    const Pending oldest = pending_.front();
    pending_.pop_front();
    answer(oldest, false, controller_status_t::REFUSAL_BAD_VALUE, "no answer from the board (too many pending)");
  }
  pending_.push_back({tx_seq_ + 1, r.request_id, r.session_id, r.kind, bus_.now_us() + kRequestAnswerUs});
  ++requests_forwarded_;
  send(p);  // may lose the link, which answers the pending requests
}

void BridgeNode::on_command(const actuator_cmd_t& c) {
  if (state_ != LinkState::kReady) return;
  if (c.stream_id != static_cast<int64_t>(board_stream_) || board_stream_ == 0U) {
    ++foreign_commands_;
    return;
  }
  link::HostCommandPayload h{};
  h.session = session_;
  h.tick = static_cast<uint32_t>(static_cast<uint64_t>(c.seq));
  h.f_cmd = static_cast<float>(c.f_r);
  send(h);
  ++commands_forwarded_;
}

void BridgeNode::publish_controller_status(int64_t now) {
  (void)now;
  controller_status_t s = answer_;
  s.utime = bus_.wall_us();
  s.mode = static_cast<int8_t>(board_.mode);
  s.faults = board_.faults;
  s.robot_mass_kg = widen(board_.robot_mass_kg);
  s.kp_acc_kg = widen(board_.kp_acc_kg);
  s.ki_acc_n_s_per_m = widen(board_.ki_acc_n_s_per_m);
  s.kp_force = widen(board_.kp_force);
  s.kd_force_s = widen(board_.kd_force_s);
  s.force_limit_n = widen(payload_.force_limit_n);
  s.samples = s.estimates = s.commands = telemetry_;
  s.seq_gaps = seq_gaps_;
  s.saturated = saturated_;
  s.last_seq = last_seq_;
  s.compute_us_p50 = s.compute_us_p99 = kNaN;  // the board reports its maximum only
  s.compute_us_max = board_.max_loop_us;
  s.latency_us_p50 = s.latency_us_p99 = s.latency_us_max = kNaN;
  s.deadline_misses = board_.overruns;
  s.degraded = board_.degraded != 0U;
  s.owner_session = board_.owner != 0U ? (owner_session_id_ != 0 ? owner_session_id_ : board_.owner) : 0;
  s.f_des_n = widen(board_.f_des);
  s.transition_reason = static_cast<int8_t>(board_.transition_reason);
  s.transition_text = controller::to_string(static_cast<controller::Reason>(board_.transition_reason));
  s.transitions = transitions_;
  s.stream_id = board_stream_;
  s.source_id = source_id_;
  s.estimator_id = source_id_;
  s.rejected_samples = 0;
  s.requests_received = requests_forwarded_ + requests_refused_;
  s.requests_dropped = limiter_.refused() + refusal_limiter_.refused();
  s.requests_unauthenticated = auth_.unauthenticated();
  s.requests_replayed = auth_.replayed();
  s.requests_stale = auth_.stale();
  s.decode_errors = counted_.crc_errors + decoder_.counters().crc_errors;
  s.sample_lost = state_ != LinkState::kReady;
  bus_.publish(channels_.controller_status(), s);
}

bridge_status_t BridgeNode::bridge_status() const {
  bridge_status_t b{};
  b.utime = bus_.wall_us();
  b.state = static_cast<int8_t>(state_);
  b.state_text = state_text_;
  b.device = options_.device;
  b.loop_mode = static_cast<int8_t>(payload_.loop_mode);
  b.session = session_;
  b.board_stream_id = board_stream_;
  b.firmware_build = board_.firmware_build;
  b.config_fingerprint = fingerprint_;
  b.board_fingerprint = board_.config_fingerprint;
  const link::DecodeCounters& d = decoder_.counters();
  b.frames = counted_.frames + d.frames;
  b.telemetry = telemetry_;
  b.crc_errors = counted_.crc_errors + d.crc_errors;
  b.cobs_errors = counted_.cobs_errors + d.cobs_errors;
  b.length_errors = counted_.length_errors + d.length_errors;
  b.version_errors = counted_.version_errors + d.version_errors;
  b.resyncs = counted_.overflows + d.overflows;
  b.seq_gaps = seq_gaps_;
  b.rx_bytes_per_s = rx_rate_;
  b.tx_bytes_per_s = tx_rate_;
  b.heartbeat_rtt_us = rtt_us_;
  b.reconnects = reconnects_;
  b.last_outage_s = last_outage_s_;
  b.disconnected_s = disconnected_s_ + (lost_us_ >= 0 ? static_cast<double>(bus_.now_us() - lost_us_) * 1e-6 : 0.0);
  b.requests_forwarded = requests_forwarded_;
  b.requests_refused = requests_refused_;
  b.commands_forwarded = commands_forwarded_;
  b.board_overruns = board_.overruns;
  b.board_max_loop_us = board_.max_loop_us;
  b.board_heartbeat_misses = board_.heartbeat_misses;
  b.board_stale_frames = board_.stale_frames;
  b.board_tx_dropped = board_.tx_dropped;
  b.board_requests_dropped = board_.requests_dropped;
  b.board_commands_rejected = board_.commands_rejected;
  b.board_frames_rx = board_.frames_rx;
  b.board_crc_errors = board_.crc_errors;
  b.board_mode = static_cast<int8_t>(board_.mode);
  b.board_faults = board_.faults;
  b.last_nack = last_nack_;
  return b;
}

void BridgeNode::publish_bridge_status(int64_t now) {
  if (last_status_us_ > 0 && now > last_status_us_) {
    const double dt = static_cast<double>(now - last_status_us_) * 1e-6;
    rx_rate_ = static_cast<double>(rx_bytes_ - rx_bytes_at_status_) / dt;
    tx_rate_ = static_cast<double>(tx_bytes_ - tx_bytes_at_status_) / dt;
  }
  last_status_us_ = now;
  rx_bytes_at_status_ = rx_bytes_;
  tx_bytes_at_status_ = tx_bytes_;
  bus_.publish(channels_.bridge_status(), bridge_status());
}

std::string BridgeNode::summary_json() const {
  const bridge_status_t b = bridge_status();
  nlohmann::ordered_json j;
  j["state"] = to_string(state_);
  j["state_text"] = b.state_text;
  j["device"] = b.device;
  j["frames"] = b.frames;
  j["telemetry"] = b.telemetry;
  if (options_.pil) {
    j["pil_forwarded"] = pil_forwarded_;
    j["pil_dropped_not_ready"] = pil_dropped_;
    j["pil_answered"] = pil_answered_;
    j["pil_resends_answered_again"] = pil_resends_;
  }
  j["seq_gaps"] = b.seq_gaps;
  j["crc_errors"] = b.crc_errors;
  j["cobs_errors"] = b.cobs_errors;
  j["length_errors"] = b.length_errors;
  j["version_errors"] = b.version_errors;
  j["resyncs"] = b.resyncs;
  j["reconnects"] = b.reconnects;
  j["last_outage_s"] = b.last_outage_s;
  j["disconnected_s"] = b.disconnected_s;
  j["heartbeat_rtt_us"] = b.heartbeat_rtt_us;
  j["requests_forwarded"] = b.requests_forwarded;
  j["requests_refused"] = b.requests_refused;
  j["commands_forwarded"] = b.commands_forwarded;
  j["tx_dropped"] = tx_dropped_;
  // board_*: the board's own STATUS counters, since its last boot (a reset board starts them
  // again; lucid-board-emu's summary adds up every board of its run).
  j["board_overruns"] = b.board_overruns;
  j["board_max_loop_us"] = b.board_max_loop_us;
  // The firmware's own tick cost (STATUS; 0 where the board does not measure it, as the emulator).
  j["board_cycle_source"] = board_.cycle_source == 1   ? "DWT CYCCNT"
                            : board_.cycle_source == 2 ? "QEMU instructions"
                                                       : "none";
  j["board_tick_cycles_mean"] = board_.tick_cycles_mean;
  j["board_tick_cycles_max"] = board_.tick_cycles_max;
  static constexpr const char* kPartNames[link::kTickParts] = {"receive", "estimator", "control", "frames", "transmit"};
  for (int p = 0; p < link::kTickParts; ++p) j["board_tick_parts"][kPartNames[p]] = board_.part_cycles_mean[p];
  j["board_heartbeat_misses"] = b.board_heartbeat_misses;
  j["board_stale_frames"] = b.board_stale_frames;
  j["board_tx_dropped"] = b.board_tx_dropped;
  j["board_commands_rejected"] = b.board_commands_rejected;
  j["last_nack"] = b.last_nack;
  return j.dump(2) + "\n";
}

}  // namespace lucid::hw_bridge
