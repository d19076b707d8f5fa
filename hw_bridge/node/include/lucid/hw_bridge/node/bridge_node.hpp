// SPDX-License-Identifier: MIT
#pragma once
// lucid-hw-bridge as a node on a lucid::Bus: the host's end of the board link.
//
//   device   opened non-blocking (SerialPort); lost (unplugged, emulator gone) or silent for
//            link_timeout_s -> closed and opened again with exponential backoff.
//   handshake on connect: HEARTBEATs of a fresh link session; the board's STATUS names its
//            protocol, firmware build and the fingerprint of the CONFIG it holds; a different
//            fingerprint -> CONFIG; the ACK and a STATUS with our fingerprint -> READY. A build
//            other than --expect-build, or a NACKed CONFIG -> REFUSED: nothing is forwarded
//            that could arm the board, and BRIDGE_STATUS says why.
//   telemetry -> SENSOR (stream = the board's stream id, seq = the board's tick), the board's
//            estimate on ESTIMATE, and in board-loop mode the applied force on COMMAND and the
//            board supervisor's state on CONTROLLER_STATUS: lcm-spy, lucid record, replay,
//            metrics and plot work as with the simulator.
//   requests CONTROLLER_REQUEST -> REQUEST, only authenticated live ones (RequestAuthenticator:
//            the MAC under the operators' key, utime within controller.request_max_age_s of now
//            and after the bridge started, auth_counter growing per session), rate limited,
//            request_id growing per session, and only when READY (a fault reset also before,
//            so a board left in FAULT can be recovered). The board's ACK is the answer.
//   host loop COMMAND of the board's stream -> HOST_COMMAND (the board's gate decides).
//   pil      (--pil) PIL_SENSOR (the plant's samples) -> PIL_SENSOR frames while READY; each
//            TELEMETRY answers one (pil_tick): SENSOR, ESTIMATE and COMMAND carry the plant's seq,
//            and the force goes to the plant on PIL_COMMAND (its stream). A PIL board without
//            --pil, or --pil with a board that reads its own sensors, is REFUSED.
//   capture  (--capture DIR) every byte each way, for lucid-fw-pil-replay.
//   BRIDGE_STATUS at 10 Hz and on every link state change.
// One thread; no allocation per frame once the buffers have grown.

#include <cstdint>
#include <cstdio>
#include <deque>
#include <functional>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/bridge_status_t.hpp>
#include <lucid/controller_request_t.hpp>
#include <lucid/controller_status_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "lucid/common/bus.hpp"
#include "lucid/common/request_auth.hpp"
#include "lucid/config/config.hpp"
#include "lucid/core/rate_limiter.hpp"
#include "lucid/hw_bridge/config_payload.hpp"
#include "lucid/hw_bridge/serial_port.hpp"
#include "lucid/link/frames.hpp"

namespace lucid::hw_bridge {

struct BridgeOptions {
  std::string device;            ///< serial device or pty path
  int64_t baud = 2000000;        ///< termios rate (a pty ignores it)
  uint32_t expect_build = 0;     ///< firmware build the board must report (0: any, reported)
  std::string estimate_channel;  ///< where the board's estimate goes ("": the ESTIMATE channel)
  double link_timeout_s = 0.5;   ///< no frame for this long: the link is lost, reconnect
  double backoff_min_s = 0.05;   ///< first reopen delay; doubles per failure
  double backoff_max_s = 2.0;    ///< ... up to this
  double status_period_s = 0.1;  ///< BRIDGE_STATUS (and CONTROLLER_STATUS) period
  bool publish_estimate = true;  ///< false: a host estimator owns the estimate channel
  /// Processor in the loop: the board computes on the plant's samples (lucid-plant-sim --pil on
  /// PIL_SENSOR) forwarded as PIL_SENSOR frames, and its force goes back on PIL_COMMAND.
  bool pil = false;
  std::string capture_dir;     ///< "": none; else host_to_board.bin and board_to_host.bin, every byte
  std::optional<AuthKey> key;  ///< the operators' request key (none: requests refused while controller.require_auth)
};

enum class LinkState : int8_t {
  kDisconnected = bridge_status_t::STATE_DISCONNECTED,
  kConnecting = bridge_status_t::STATE_CONNECTING,
  kConfiguring = bridge_status_t::STATE_CONFIGURING,
  kReady = bridge_status_t::STATE_READY,
  kRefused = bridge_status_t::STATE_REFUSED,
};

[[nodiscard]] const char* to_string(LinkState s);
[[nodiscard]] const char* to_string(link::AckReason r);

class BridgeNode {
 public:
  /// Throws ConfigError when the configuration cannot be sent (config_payload()).
  BridgeNode(const SystemConfig& config, Bus& bus, const Channels& channels, const BridgeOptions& options);

  /// One pass: (re)opens the device when due, waits up to `timeout_us` for the device or the
  /// bus, handles what arrived, sends heartbeats, publishes the status when due.
  void poll_once(int64_t timeout_us);
  /// run()'s wait per pass (a pass ends earlier when the device or the bus has data, or the next
  /// heartbeat is due).
  static constexpr int64_t kMaxWaitUs = 10000;
  /// poll_once() until `stop()`, each waiting at most `wait_us` (0: busy polling, --busy-poll).
  void run(const std::function<bool()>& stop, int64_t wait_us = kMaxWaitUs);

  [[nodiscard]] LinkState state() const { return state_; }
  [[nodiscard]] const std::string& state_text() const { return state_text_; }
  [[nodiscard]] bridge_status_t bridge_status() const;
  [[nodiscard]] std::string summary_json() const;
  [[nodiscard]] uint32_t session() const { return session_; }

 private:
  struct Pending {
    uint32_t frame_seq;
    int64_t request_id;
    int64_t session_id;
    int8_t kind;
    int64_t deadline_us;  ///< no ACK by then: answered "no answer from the board"
  };
  /// Why the link is REFUSED: what ends it.
  enum class Refusal : uint8_t { kNone, kBuild, kConfig, kBoardState };
  struct FileCloser {
    void operator()(std::FILE* f) const;
  };

  /// A pending request gets its ACK within this, or an answer saying it got none.
  static constexpr int64_t kRequestAnswerUs = 1000000;
  /// One read_device() reads for at most this long (and never past a due heartbeat), so that a
  /// bridge behind the board's stream still sends its heartbeats and handles the bus (a disarm
  /// request, the controller's commands) between reads, us.
  static constexpr int64_t kReadBudgetUs = 2000;

  void open_device(int64_t now);
  void lose_link(int64_t now, const std::string& why);
  void set_state(LinkState s, const std::string& text);
  void refuse(Refusal why, const std::string& text);
  void expire_pending(int64_t now);
  void read_device(int64_t now);
  void flush_tx();
  template <class P>
  void send(const P& payload);
  void on_frame(int64_t now);
  void on_telemetry(const link::TelemetryPayload& t, uint32_t seq, int64_t now);
  void on_status(const link::StatusPayload& s, int64_t now);
  void on_ack(const link::AckPayload& a);
  void on_request(const controller_request_t& r);
  void on_command(const actuator_cmd_t& c);
  void on_pil_sample(const sensor_sample_t& s);
  void capture(std::FILE* f, const uint8_t* bytes, std::size_t n);
  void answer(const controller_request_t& r, bool accepted, int8_t refusal, const std::string& text);
  void answer(const Pending& p, bool accepted, int8_t refusal, const std::string& text);
  void publish_controller_status(int64_t now);
  void publish_bridge_status(int64_t now);
  void send_config(int64_t now);
  [[nodiscard]] bool board_loop() const { return payload_.loop_mode == 0; }
  /// Sends CONFIGs without autostart from now on (see autostart_fingerprint_), saying `why`.
  void drop_autostart(const char* why);
  /// A CONFIG fingerprint of this bridge's: the one it sends now, or the autostart one.
  [[nodiscard]] bool ours(uint32_t fingerprint) const {
    return fingerprint == fingerprint_ || (autostart_fingerprint_ != 0U && fingerprint == autostart_fingerprint_);
  }

  SystemConfig config_;
  Bus& bus_;
  Channels channels_;
  BridgeOptions options_;
  std::string estimate_channel_;
  link::ConfigPayload payload_;
  link::ModelPayload model_;  ///< sent before the CONFIG when it runs the agnostic estimator
  uint32_t model_seq_ = 0;
  uint32_t fingerprint_;
  /// The fingerprint of the CONFIG with controller.autostart (0: not configured). That CONFIG
  /// goes only to a board this bridge process finds without one, until it is in force; from
  /// the first sign of anything else (a board holding another CONFIG, a board that restarted,
  /// a board armed or faulted) every CONFIG carries no autostart (drop_autostart()), so that
  /// only a request arms the board. A board still holding the autostart one holds this bridge's.
  uint32_t autostart_fingerprint_ = 0;
  int64_t source_id_;
  int64_t start_wall_us_;

  SerialPort port_;
  link::FrameDecoder decoder_{/*join_mid_stream=*/true};
  link::DecodeCounters counted_{};  ///< the decoders' counters of earlier connections
  std::vector<uint8_t> rx_;
  std::size_t rx_at_ = 0, rx_len_ = 0;  ///< rx_[rx_at_, rx_len_): read, not decoded yet (the budget ran out)
  std::vector<uint8_t> tx_;
  std::size_t tx_limit_ = 1U << 16U;
  int64_t tx_dropped_ = 0;
  uint32_t tx_seq_ = 0;
  uint32_t session_ = 0;
  LinkState state_ = LinkState::kDisconnected;
  std::string state_text_ = "not opened yet";
  Refusal refusal_ = Refusal::kNone;
  uint32_t config_seq_ = 0;  ///< the frame seq of the CONFIG last sent
  bool heard_since_open_ = false;
  bool counting_gaps_ = false;  ///< the previous TELEMETRY came while READY
  int64_t next_open_us_ = 0;
  double backoff_s_;
  int64_t opened_us_ = 0;
  int64_t last_rx_us_ = 0;
  int64_t lost_us_ = -1;  ///< when the link was lost (-1: never, or back)
  int64_t reconnects_ = 0;
  bool ever_connected_ = false;
  double last_outage_s_ = 0.0;
  double disconnected_s_ = 0.0;
  int64_t next_heartbeat_us_ = 0;
  int64_t heartbeat_period_us_;
  int64_t config_sent_us_ = -1;
  int config_attempts_ = 0;
  double rtt_us_;

  // the board's stream
  uint32_t board_stream_ = 0;
  bool have_seq_ = false;
  int64_t last_seq_ = 0;
  bool have_time_ = false;
  int64_t last_board_us_ = 0;
  int64_t time_offset_us_ = 0;
  int64_t telemetry_ = 0;
  int64_t seq_gaps_ = 0;
  int64_t saturated_ = 0;
  int8_t last_mode_ = -1;
  int64_t transitions_ = 0;
  link::StatusPayload board_{};
  bool have_board_status_ = false;
  std::string last_nack_;

  // requests
  RateLimiter limiter_;
  RateLimiter refusal_limiter_;  ///< answers to requests that fail authentication
  RequestAuthenticator auth_;
  std::map<int64_t, int64_t> last_request_id_;  ///< per session_id (bounded: oldest dropped)
  std::deque<Pending> pending_;
  int64_t requests_forwarded_ = 0;
  int64_t requests_refused_ = 0;
  int64_t commands_forwarded_ = 0;
  int64_t foreign_commands_ = 0;
  controller_status_t answer_{};  ///< the request fields of the last answer
  int64_t owner_session_id_ = 0;  ///< the full session id of the client that armed

  // processor in the loop
  int64_t plant_stream_ = 0;
  int64_t last_pil_seq_ = -1;     ///< the newest plant seq sent
  int64_t last_pil_answer_ = -1;  ///< the newest plant seq a TELEMETRY answered
  /// A lockstep resend of an unanswered sample goes to the board again after this, us.
  static constexpr int64_t kPilResendUs = 200000;
  int64_t last_pil_sent_us_ = 0;
  int64_t pil_forwarded_ = 0, pil_dropped_ = 0, pil_answered_ = 0, pil_resends_ = 0;
  actuator_cmd_t last_pil_command_{};
  bool have_pil_command_ = false;
  std::unique_ptr<std::FILE, FileCloser> capture_tx_, capture_rx_;

  // status
  int64_t next_status_us_ = 0;
  int64_t rx_bytes_ = 0, tx_bytes_ = 0;
  int64_t rx_bytes_at_status_ = 0, tx_bytes_at_status_ = 0;
  int64_t last_status_us_ = 0;
  double rx_rate_ = 0.0, tx_rate_ = 0.0;
};

}  // namespace lucid::hw_bridge
