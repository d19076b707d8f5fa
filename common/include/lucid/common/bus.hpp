// SPDX-License-Identifier: MIT
#pragma once
// LCM plumbing shared by every lucid process: channel names with a prefix, sized subscription
// queues and receive buffers (LCM 1.3.1 silently drops beyond 30 queued messages otherwise),
// std::function subscriptions (1.3.1 has no lambda subscribe), and waiting with microsecond
// resolution. Handlers never let an exception escape into LCM. Messages are decoded here, not
// by LCM's typed handlers (which print "error -1 decoding ...!!!" per bad message): a message
// that does not decode is counted per bus, and the process reports the count at a bounded rate
// (take_decode_errors()).

#include <lcm/lcm-cpp.hpp>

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
  [[nodiscard]] std::string estimate() const { return prefix + "ESTIMATE"; }
  [[nodiscard]] std::string command() const { return prefix + "COMMAND"; }
  [[nodiscard]] std::string sim_truth() const { return prefix + "SIM_TRUTH"; }
  [[nodiscard]] std::string controller_status() const { return prefix + "CONTROLLER_STATUS"; }
  [[nodiscard]] std::string controller_request() const { return prefix + "CONTROLLER_REQUEST"; }
};

/// For udpm:// URLs without recv_buf_size, adds one large enough for 5 kHz bursts.
[[nodiscard]] std::string lcm_url_with_buffers(const std::string& url);

/// Wall-clock time in microseconds since the Unix epoch.
[[nodiscard]] int64_t wall_utime();
/// Monotonic time in microseconds (for durations and deadlines).
[[nodiscard]] int64_t monotonic_us();
/// A fresh nonzero random 63-bit id (stream_id, source_id) from the OS's entropy: two
/// processes, or one process started twice, never share one in practice.
[[nodiscard]] int64_t new_random_id();

class Bus {
 public:
  /// Queue depth for every subscription: 20 s of a 5 kHz channel. A stalled reader loses
  /// messages only beyond this, and its sequence tracking reports the loss.
  static constexpr int kQueueCapacity = 100000;

  /// Throws lucid::ConfigError when LCM cannot be initialised with `url`.
  explicit Bus(const std::string& url);
  Bus(const Bus&) = delete;
  Bus& operator=(const Bus&) = delete;
  ~Bus();

  template <class Msg>
  void subscribe(const std::string& channel, std::function<void(const Msg&)> handler) {
    auto holder = std::make_unique<Holder<Msg>>(std::move(handler), &handler_errors_, &decode_errors_);
    lcm::Subscription* sub = lcm_.subscribe(channel, &Holder<Msg>::handle, holder.get());
    sub->setQueueCapacity(kQueueCapacity);
    holders_.push_back(std::move(holder));
  }

  template <class Msg>
  void publish(const std::string& channel, const Msg& msg) {
    if (lcm_.publish(channel, &msg) != 0) ++publish_errors_;
  }

  /// handle_for() dispatches at most this many messages per call.
  static constexpr int kMaxBatch = 256;

  /// Waits up to timeout_us for traffic, then dispatches what was already received (at most
  /// kMaxBatch). Returns the number of messages handled (0 on timeout or signal).
  int handle_for(int64_t timeout_us);

  [[nodiscard]] int64_t publish_errors() const { return publish_errors_; }
  [[nodiscard]] int64_t handler_errors() const { return handler_errors_; }
  /// Messages on subscribed channels that did not decode as their type (wrong fingerprint,
  /// truncated, garbage), since the start.
  [[nodiscard]] int64_t decode_errors() const { return decode_errors_; }
  /// Logs one warning with the decode and handler errors since the last report, at most once
  /// per `min_interval_us`. Call from the process loop (not per message).
  void report_errors(int64_t now_us, int64_t min_interval_us = 1000000);
  [[nodiscard]] const std::string& url() const { return url_; }

 private:
  struct HolderBase {
    virtual ~HolderBase() = default;
  };
  template <class Msg>
  struct Holder final : HolderBase {
    Holder(std::function<void(const Msg&)> fn, int64_t* errors, int64_t* decode_errors)
        : fn_(std::move(fn)), errors_(errors), decode_errors_(decode_errors) {}
    void handle(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
      try {
        const auto size = static_cast<int>(rbuf->data_size);
        if (msg_.decode(rbuf->data, 0, size) != size) {
          ++*decode_errors_;
          return;
        }
        fn_(msg_);
      } catch (...) {
        ++*errors_;  // never let an exception unwind through LCM's C dispatch
      }
    }
    std::function<void(const Msg&)> fn_;
    int64_t* errors_;
    int64_t* decode_errors_;
    Msg msg_{};  // decoded in place: the 5 kHz types are fixed-size, so no allocation per message
  };

  std::string url_;
  lcm::LCM lcm_;
  std::vector<std::unique_ptr<HolderBase>> holders_;
  int64_t publish_errors_ = 0;
  int64_t handler_errors_ = 0;
  int64_t decode_errors_ = 0;
  int64_t reported_decode_errors_ = 0;
  int64_t reported_handler_errors_ = 0;
  int64_t last_report_us_ = 0;
};

}  // namespace lucid
