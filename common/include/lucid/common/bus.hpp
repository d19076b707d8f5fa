// SPDX-License-Identifier: MIT
#pragma once
// The bus seam every lucid node talks through (as Drake's DrakeLcmInterface): typed publish and
// subscribe, waiting, and time. `LcmBus` is LCM (UDP multicast, so every process stays
// network-transparent); `FakeBus` (fake_bus.hpp) is an in-memory bus with a fake clock, for
// node tests without UDP and without processes.
//
// Messages are encoded and decoded here, not by LCM's typed handlers (which print
// "error -1 decoding ...!!!" per bad message and allocate per publish): a message that does not
// decode is counted, and the process reports the counts at a bounded rate (report_errors()).
// Handlers never let an exception escape into the bus. A Bus is used from one thread.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace lucid {

/// Default channel names; every process prepends --channel-prefix.
struct Channels {
  std::string prefix;
  [[nodiscard]] std::string sensor() const { return prefix + "SENSOR"; }
  std::string estimate_name = "ESTIMATE";  ///< e.g. ESTIMATE_SHADOW for an estimator that only compares
  [[nodiscard]] std::string estimate() const { return prefix + estimate_name; }
  [[nodiscard]] std::string command() const { return prefix + "COMMAND"; }
  [[nodiscard]] std::string sim_truth() const { return prefix + "SIM_TRUTH"; }
  [[nodiscard]] std::string controller_status() const { return prefix + "CONTROLLER_STATUS"; }
  [[nodiscard]] std::string controller_request() const { return prefix + "CONTROLLER_REQUEST"; }
  [[nodiscard]] std::string bridge_status() const { return prefix + "BRIDGE_STATUS"; }
  [[nodiscard]] std::string estimator_request() const { return prefix + "ESTIMATOR_REQUEST"; }
  [[nodiscard]] std::string estimator_status() const { return prefix + "ESTIMATOR_STATUS"; }
  /// Processor in the loop: the plant's own samples, and the board's force back to the plant.
  [[nodiscard]] std::string pil_sensor() const { return prefix + "PIL_SENSOR"; }
  [[nodiscard]] std::string pil_command() const { return prefix + "PIL_COMMAND"; }
};

/// For udpm:// URLs without recv_buf_size, adds one large enough for 5 kHz bursts.
[[nodiscard]] std::string lcm_url_with_buffers(const std::string& url);

/// Wall-clock time in microseconds since the Unix epoch.
[[nodiscard]] int64_t wall_utime();
/// Monotonic time in microseconds (for durations and deadlines).
[[nodiscard]] int64_t monotonic_us();
/// A configured duration in seconds as microseconds (truncated, as every process converts it).
[[nodiscard]] inline int64_t seconds_to_us(double s) { return static_cast<int64_t>(s * 1e6); }
/// A fresh nonzero random 63-bit id (stream_id, source_id) from the OS's entropy: two
/// processes, or one process started twice, never share one in practice.
[[nodiscard]] int64_t new_random_id();

class Bus {
 public:
  /// Raw bytes of one message as received.
  using RawHandler = std::function<void(const uint8_t* data, std::size_t size)>;

  /// handle_for() dispatches at most this many messages per call.
  static constexpr int kMaxBatch = 256;

  Bus() = default;
  Bus(const Bus&) = delete;
  Bus& operator=(const Bus&) = delete;
  virtual ~Bus();

  /// Calls `handler` with every message on `channel` that decodes as `Msg`. The message is
  /// decoded in place into one object per subscription: the fixed-size 5 kHz types cost no
  /// allocation per message.
  template <class Msg>
  void subscribe(const std::string& channel, std::function<void(const Msg&)> handler) {
    auto holder = std::make_unique<Holder<Msg>>(std::move(handler));
    Holder<Msg>* h = holder.get();
    holders_.push_back(std::move(holder));
    subscribe_raw(channel, [this, h](const uint8_t* data, std::size_t size) {
      try {
        const auto n = static_cast<int>(size);
        if (h->msg.decode(data, 0, n) != n) {
          ++decode_errors_;
          return;
        }
        h->fn(h->msg);
      } catch (...) {
        ++handler_errors_;  // never let an exception unwind through the bus's dispatch
      }
    });
  }

  /// Encodes into a buffer this bus keeps (no allocation once it has grown) and sends.
  template <class Msg>
  void publish(const std::string& channel, const Msg& msg) {
    const int size = msg.getEncodedSize();
    if (size < 0) {
      ++publish_errors_;
      return;
    }
    if (buffer_.size() < static_cast<std::size_t>(size)) buffer_.resize(static_cast<std::size_t>(size));
    if (msg.encode(buffer_.data(), 0, size) != size ||
        publish_raw(channel, buffer_.data(), static_cast<std::size_t>(size)) != 0) {
      ++publish_errors_;
    }
  }

  /// Sends bytes that are already an encoded message (a log's event, republished as recorded).
  /// Returns false (and counts a publish error) when they were not sent.
  bool forward(const std::string& channel, const uint8_t* data, std::size_t size) {
    if (publish_raw(channel, data, size) == 0) return true;
    ++publish_errors_;
    return false;
  }

  /// Waits up to timeout_us for traffic, then dispatches what was already received (at most
  /// kMaxBatch). Returns the number of messages handled (0 on timeout or signal).
  virtual int handle_for(int64_t timeout_us) = 0;
  /// This bus's monotonic clock in microseconds: nodes take their time from here.
  [[nodiscard]] virtual int64_t now_us() const = 0;
  /// This bus's wall clock in microseconds since the Unix epoch (message utime stamps).
  [[nodiscard]] virtual int64_t wall_us() const = 0;
  [[nodiscard]] virtual const std::string& url() const = 0;
  /// A file descriptor that is readable when handle_for(0) has traffic to dispatch, for a
  /// caller that poll()s it together with its own (a serial device); -1 when there is none.
  [[nodiscard]] virtual int fileno() const { return -1; }

  [[nodiscard]] int64_t publish_errors() const { return publish_errors_; }
  [[nodiscard]] int64_t handler_errors() const { return handler_errors_; }
  /// Messages on subscribed channels that did not decode as their type (wrong fingerprint,
  /// truncated, garbage), since the start.
  [[nodiscard]] int64_t decode_errors() const { return decode_errors_; }
  /// Logs one warning with the decode and handler errors since the last report, at most once
  /// per `min_interval_us`. Call from the process loop (not per message).
  void report_errors(int64_t now_us, int64_t min_interval_us = 1000000);

 protected:
  virtual void subscribe_raw(const std::string& channel, RawHandler handler) = 0;
  /// Returns 0 when the bytes were sent.
  virtual int publish_raw(const std::string& channel, const uint8_t* data, std::size_t size) = 0;

 private:
  struct HolderBase {
    virtual ~HolderBase() = default;
  };
  template <class Msg>
  struct Holder final : HolderBase {
    explicit Holder(std::function<void(const Msg&)> f) : fn(std::move(f)) {}
    std::function<void(const Msg&)> fn;
    Msg msg{};
  };

  std::vector<std::unique_ptr<HolderBase>> holders_;
  std::vector<uint8_t> buffer_;
  int64_t publish_errors_ = 0;
  int64_t handler_errors_ = 0;
  int64_t decode_errors_ = 0;
  int64_t reported_decode_errors_ = 0;
  int64_t reported_handler_errors_ = 0;
  int64_t last_report_us_ = 0;
};

/// The bus over LCM. Every subscription gets a deep queue (LCM 1.3.1 silently drops beyond 30
/// queued messages otherwise) and udpm:// URLs a receive buffer sized for 5 kHz bursts.
///
/// In-process delivery (composed nodes, `lucid-node --estimator --controller`): a channel named
/// by deliver_in_process() that this bus both publishes and reads takes no network hop to its
/// own subscribers. Every message is still published on LCM (loggers, lcm-spy and other hosts
/// see it), handed to this bus's subscribers of the channel right after the dispatch that
/// published it (or at the next handle_for()), and its copy looped back by the network is
/// dropped: the copies come back in publish order, matched by size and content hash (counted in
/// own_echoes()). A message on the channel from another process is delivered as usual, so a
/// second publisher is still seen. Limits: more than kLocalSlots own messages published without
/// a dispatch in between take the network way (delivered, possibly after later ones); if this
/// bus leaves more than 1024 own copies unread, the oldest is forgotten (echoes_forgotten()) and
/// its copy, should it still come, is delivered a second time. fileno() does not signal
/// messages waiting in process: a caller that poll()s it calls handle_for(0) after publishing.
class LcmBus final : public Bus {
 public:
  /// Queue depth for every subscription: 20 s of a 5 kHz channel. A stalled reader loses
  /// messages only beyond this, and its sequence tracking reports the loss.
  static constexpr int kQueueCapacity = 100000;
  /// In-process messages waiting for delivery, per channel.
  static constexpr int kLocalSlots = 64;
  /// Bytes reserved for each of them at set-up (a larger message grows its slot once).
  static constexpr std::size_t kReservedMessageBytes = 512;

  /// Throws lucid::ConfigError when LCM cannot be initialised with `url`.
  explicit LcmBus(const std::string& url);
  ~LcmBus() override;

  /// Delivers this bus's own messages on `channel` in process (see the class comment). Call
  /// before or after subscribing; setup only (allocates).
  void deliver_in_process(const std::string& channel);
  /// Messages delivered in process, and network echoes of them dropped, since the start.
  [[nodiscard]] int64_t delivered_in_process() const;
  [[nodiscard]] int64_t own_echoes() const;
  /// Own messages whose copy was still awaited when 1024 newer ones were (see the class comment).
  [[nodiscard]] int64_t echoes_forgotten() const;

  int handle_for(int64_t timeout_us) override;
  [[nodiscard]] int64_t now_us() const override { return monotonic_us(); }
  [[nodiscard]] int64_t wall_us() const override { return wall_utime(); }
  [[nodiscard]] const std::string& url() const override { return url_; }
  [[nodiscard]] int fileno() const override;

 protected:
  void subscribe_raw(const std::string& channel, RawHandler handler) override;
  int publish_raw(const std::string& channel, const uint8_t* data, std::size_t size) override;

 private:
  struct Impl;
  std::string url_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lucid
