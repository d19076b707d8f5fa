// SPDX-License-Identifier: MIT
#include "lucid/common/bus.hpp"

#include <spdlog/spdlog.h>
#include <sys/select.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <random>

#include <lcm/lcm-cpp.hpp>

#include "lucid/common/config_error.hpp"

namespace lucid {

std::string lcm_url_with_buffers(const std::string& url) {
  if (url.rfind("udpm://", 0) != 0 || url.find("recv_buf_size") != std::string::npos) return url;
  // 2 MiB: no loss up to ~250 k msgs/s on this class of machine (capped by net.core.rmem_max).
  return url + (url.find('?') == std::string::npos ? "?" : "&") + "recv_buf_size=2097152";
}

int64_t wall_utime() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

int64_t monotonic_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int64_t new_random_id() {
  std::random_device rd;  // getrandom(2) on Linux
  for (;;) {
    const uint64_t v = (static_cast<uint64_t>(rd()) << 32U) ^ static_cast<uint64_t>(rd());
    const auto id = static_cast<int64_t>(v & 0x7fffffffffffffffULL);
    if (id != 0) return id;
  }
}

Bus::~Bus() = default;

namespace {

/// FNV-1a, 64 bits: tells this bus's own messages from others' on an in-process channel.
uint64_t content_hash(const uint8_t* data, std::size_t size) {
  uint64_t h = 14695981039346656037ULL;
  for (std::size_t i = 0; i < size; ++i) h = (h ^ data[i]) * 1099511628211ULL;
  return h;
}

}  // namespace

struct LcmBus::Impl {
  explicit Impl(const std::string& url) : lcm(url) {}
  /// Own messages whose network copy may still come, per in-process channel: a backlog of this
  /// many (200 ms of a 5 kHz channel) unread by this bus before the oldest is forgotten.
  static constexpr int kEchoSlots = 1024;
  /// A channel whose own messages are delivered in process (deliver_in_process()).
  struct Local {
    std::string name;
    std::vector<RawHandler*> handlers;  ///< this bus's subscribers of the channel
    struct Slot {
      std::vector<uint8_t> bytes;  ///< reserved at set-up; grows once if a message is larger
      std::size_t size = 0;
    };
    std::array<Slot, kLocalSlots> pending{};  ///< ring of messages waiting for delivery
    int head = 0;
    int count = 0;
    struct Echo {
      uint64_t hash;
      std::size_t size;
    };
    /// FIFO of own messages delivered in process, in publish order: their network copies come
    /// back over one socket in that order, so a copy that matches entry i also tells that the
    /// copies of the entries before i were lost.
    std::array<Echo, kEchoSlots> echoes{};
    int echo_head = 0;
    int echo_count = 0;
    int64_t echo_overflows = 0;  ///< forgotten unmatched (their late copies would be delivered)
    /// The verdict for the message of one dispatch, shared by every subscription to the channel.
    uint64_t verdict_dispatch = 0;
    bool verdict_echo = false;

    /// Queues an own message; false when the ring is full (its network copy then delivers it).
    bool push(const uint8_t* data, std::size_t size) {
      if (count == kLocalSlots) return false;
      Slot& s = pending[static_cast<std::size_t>((head + count) % kLocalSlots)];
      if (s.bytes.size() < size) s.bytes.resize(size);
      std::copy(data, data + size, s.bytes.begin());
      s.size = size;
      ++count;
      if (echo_count == kEchoSlots) {  // forget the oldest
        echo_head = (echo_head + 1) % kEchoSlots;
        --echo_count;
        ++echo_overflows;
      }
      echoes[static_cast<std::size_t>((echo_head + echo_count) % kEchoSlots)] = {content_hash(data, size), size};
      ++echo_count;
      return true;
    }
    /// True (and forgotten, with every older entry) when `data` is the network copy of an own
    /// message delivered in process.
    bool take_echo(const uint8_t* data, std::size_t size) {
      if (echo_count == 0) return false;
      const uint64_t h = content_hash(data, size);
      for (int i = 0; i < echo_count; ++i) {
        const Echo& e = echoes[static_cast<std::size_t>((echo_head + i) % kEchoSlots)];
        if (e.size == size && e.hash == h) {
          echo_head = (echo_head + i + 1) % kEchoSlots;
          echo_count -= i + 1;
          return true;
        }
      }
      return false;
    }
  };
  struct Sub {
    std::string channel;
    RawHandler fn;
    Local* local = nullptr;
    Impl* impl = nullptr;
    void handle(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
      const auto* data = static_cast<const uint8_t*>(rbuf->data);
      const auto size = static_cast<std::size_t>(rbuf->data_size);
      if (local != nullptr) {
        // LCM hands one message to every subscription of its channel: judge it once.
        if (local->verdict_dispatch != impl->dispatch) {
          local->verdict_dispatch = impl->dispatch;
          local->verdict_echo = local->take_echo(data, size);
          if (local->verdict_echo) ++impl->echoes;
        }
        if (local->verdict_echo) return;
      }
      fn(data, size);
    }
  };
  /// Delivers what waits on every in-process channel; returns how many messages.
  int deliver_pending() {
    int n = 0;
    for (auto& l : locals) {
      while (l->count > 0) {
        // The slot stays taken while its handlers run: one of them may publish on the channel.
        const Local::Slot& s = l->pending[static_cast<std::size_t>(l->head)];
        for (RawHandler* h : l->handlers) (*h)(s.bytes.data(), s.size);
        l->head = (l->head + 1) % kLocalSlots;
        --l->count;
        ++n;
      }
    }
    delivered += n;
    return n;
  }
  [[nodiscard]] Local* local(const std::string& channel) const {
    for (const auto& l : locals) {
      if (l->name == channel) return l.get();
    }
    return nullptr;
  }
  lcm::LCM lcm;
  std::vector<std::unique_ptr<Sub>> subs;
  std::vector<std::unique_ptr<Local>> locals;
  uint64_t dispatch = 0;  ///< counts lcm.handle() calls: one message each
  int64_t delivered = 0;
  int64_t echoes = 0;
};

LcmBus::LcmBus(const std::string& url) : url_(lcm_url_with_buffers(url)), impl_(std::make_unique<Impl>(url_)) {
  if (!impl_->lcm.good()) {
    throw ConfigError("--lcm-url '" + url_ +
                      "': LCM could not start (is there a multicast route? e.g. "
                      "'ip route add 224.0.0.0/4 dev lo')");
  }
}

LcmBus::~LcmBus() = default;

void LcmBus::subscribe_raw(const std::string& channel, RawHandler handler) {
  auto sub = std::make_unique<Impl::Sub>();
  sub->channel = channel;
  sub->fn = std::move(handler);
  sub->impl = impl_.get();
  if (Impl::Local* l = impl_->local(channel); l != nullptr) {
    sub->local = l;
    l->handlers.push_back(&sub->fn);
  }
  lcm::Subscription* s = impl_->lcm.subscribe(channel, &Impl::Sub::handle, sub.get());
  s->setQueueCapacity(kQueueCapacity);
  impl_->subs.push_back(std::move(sub));
}

void LcmBus::deliver_in_process(const std::string& channel) {
  if (impl_->local(channel) != nullptr) return;
  auto l = std::make_unique<Impl::Local>();
  l->name = channel;
  for (auto& slot : l->pending) slot.bytes.resize(kReservedMessageBytes);  // no allocation in the loop
  for (const auto& sub : impl_->subs) {
    if (sub->channel != channel) continue;
    sub->local = l.get();
    l->handlers.push_back(&sub->fn);
  }
  impl_->locals.push_back(std::move(l));
}

int64_t LcmBus::delivered_in_process() const { return impl_->delivered; }
int64_t LcmBus::own_echoes() const { return impl_->echoes; }
int64_t LcmBus::echoes_forgotten() const {
  int64_t n = 0;
  for (const auto& l : impl_->locals) n += l->echo_overflows;
  return n;
}

int LcmBus::publish_raw(const std::string& channel, const uint8_t* data, std::size_t size) {
  const int rc = impl_->lcm.publish(channel, data, static_cast<unsigned int>(size));
  if (rc == 0 && !impl_->locals.empty()) {
    if (Impl::Local* l = impl_->local(channel); l != nullptr && !l->handlers.empty()) l->push(data, size);
  }
  return rc;
}

void Bus::report_errors(int64_t now_us, int64_t min_interval_us) {
  if (decode_errors_ == reported_decode_errors_ && handler_errors_ == reported_handler_errors_) return;
  if (last_report_us_ != 0 && now_us - last_report_us_ < min_interval_us) return;
  spdlog::warn("{} messages did not decode and {} handlers failed on {} since the last report ({} and {} in all)",
               decode_errors_ - reported_decode_errors_, handler_errors_ - reported_handler_errors_, url(),
               decode_errors_, handler_errors_);
  reported_decode_errors_ = decode_errors_;
  reported_handler_errors_ = handler_errors_;
  last_report_us_ = now_us;
}

int LcmBus::fileno() const { return impl_->lcm.getFileno(); }

int LcmBus::handle_for(int64_t timeout_us) {
  lcm::LCM& lcm = impl_->lcm;
  const int fd = lcm.getFileno();
  // Own messages published outside a dispatch (timers) go first, without waiting.
  int handled = impl_->deliver_pending();
  int64_t wait_us = timeout_us < 0 || handled > 0 ? 0 : timeout_us;
  for (;;) {
    fd_set fds;
    FD_ZERO(&fds);
    FD_SET(fd, &fds);
    timeval tv{};
    tv.tv_sec = static_cast<time_t>(wait_us / 1000000);
    tv.tv_usec = static_cast<suseconds_t>(wait_us % 1000000);
    const int ready = select(fd + 1, &fds, nullptr, nullptr, &tv);
    if (ready <= 0) return handled;  // timeout, or EINTR from a signal: the caller checks stop
    ++impl_->dispatch;
    if (lcm.handle() != 0) return handled;
    ++handled;
    // What that dispatch published in process (an estimate for the controller beside the
    // estimator) is handled now, before anything else: no hop, no wait.
    handled += impl_->deliver_pending();
    // Drain what is already queued, but give the caller its loop back after a bounded batch:
    // a flood must not keep it from its timers (sample timeout, requests, status).
    if (handled >= kMaxBatch) return handled;
    wait_us = 0;
  }
}

}  // namespace lucid
