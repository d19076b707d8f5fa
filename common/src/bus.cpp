// SPDX-License-Identifier: MIT
#include "lucid/common/bus.hpp"

#include <spdlog/spdlog.h>
#include <sys/select.h>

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

struct LcmBus::Impl {
  explicit Impl(const std::string& url) : lcm(url) {}
  struct Sub {
    RawHandler fn;
    void handle(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
      fn(static_cast<const uint8_t*>(rbuf->data), static_cast<std::size_t>(rbuf->data_size));
    }
  };
  lcm::LCM lcm;
  std::vector<std::unique_ptr<Sub>> subs;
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
  sub->fn = std::move(handler);
  lcm::Subscription* s = impl_->lcm.subscribe(channel, &Impl::Sub::handle, sub.get());
  s->setQueueCapacity(kQueueCapacity);
  impl_->subs.push_back(std::move(sub));
}

int LcmBus::publish_raw(const std::string& channel, const uint8_t* data, std::size_t size) {
  return impl_->lcm.publish(channel, data, static_cast<unsigned int>(size));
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
  int handled = 0;
  int64_t wait_us = timeout_us < 0 ? 0 : timeout_us;
  for (;;) {
    fd_set fds;
    FD_ZERO(&fds);
    FD_SET(fd, &fds);
    timeval tv{};
    tv.tv_sec = static_cast<time_t>(wait_us / 1000000);
    tv.tv_usec = static_cast<suseconds_t>(wait_us % 1000000);
    const int ready = select(fd + 1, &fds, nullptr, nullptr, &tv);
    if (ready <= 0) return handled;  // timeout, or EINTR from a signal: the caller checks stop
    if (lcm.handle() != 0) return handled;
    ++handled;
    // Drain what is already queued, but give the caller its loop back after a bounded batch:
    // a flood must not keep it from its timers (sample timeout, requests, status).
    if (handled >= kMaxBatch) return handled;
    wait_us = 0;
  }
}

}  // namespace lucid
