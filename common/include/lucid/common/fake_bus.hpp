// SPDX-License-Identifier: MIT
#pragma once
// An in-memory lucid::Bus with a fake clock, for testing nodes without UDP or processes (as
// Drake's DrakeMockLcm). What a node publishes is recorded (published<Msg>()) and, as on LCM,
// also delivered to the subscribers of that channel, the node's own included. handle_for()
// dispatches what is queued; with nothing queued it advances the clock by the timeout, so a
// node's timers run in simulated time. inject() may be called from another thread.

#include <algorithm>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "lucid/common/bus.hpp"

namespace lucid {

class FakeBus final : public Bus {
 public:
  explicit FakeBus(int64_t start_us = 1000000, int64_t wall_offset_us = 1700000000000000)
      : now_us_(start_us), wall_offset_us_(wall_offset_us) {}

  /// Queues `msg` on `channel` as another process would publish it.
  template <class Msg>
  void inject(const std::string& channel, const Msg& msg) {
    std::vector<uint8_t> bytes(static_cast<std::size_t>(msg.getEncodedSize()));
    (void)msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    inject_raw(channel, std::move(bytes));
  }
  void inject_raw(const std::string& channel, std::vector<uint8_t> bytes) {
    const std::lock_guard<std::mutex> lock(mutex_);
    queue_.emplace_back(channel, std::move(bytes));
  }

  /// Every message published on `channel` by users of this bus (not injected ones), in order.
  template <class Msg>
  [[nodiscard]] std::vector<Msg> published(const std::string& channel) const {
    std::vector<Msg> out;
    const std::lock_guard<std::mutex> lock(mutex_);
    const auto it = published_.find(channel);
    if (it == published_.end()) return out;
    for (const auto& bytes : it->second) {
      Msg m{};
      if (m.decode(bytes.data(), 0, static_cast<int>(bytes.size())) == static_cast<int>(bytes.size())) {
        out.push_back(m);
      }
    }
    return out;
  }
  void clear_published() {
    const std::lock_guard<std::mutex> lock(mutex_);
    published_.clear();
  }

  /// Moves the fake clock (both clocks move together).
  void advance_us(int64_t us) {
    const std::lock_guard<std::mutex> lock(mutex_);
    now_us_ += std::max<int64_t>(0, us);
  }

  /// Steps the wall clock alone (an NTP step): the monotonic clock goes on.
  void step_wall_us(int64_t us) {
    const std::lock_guard<std::mutex> lock(mutex_);
    wall_offset_us_ += us;
  }

  int handle_for(int64_t timeout_us) override {
    int handled = 0;
    for (; handled < kMaxBatch; ++handled) {
      std::pair<std::string, std::vector<uint8_t>> m;
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        if (queue_.empty()) break;
        m = std::move(queue_.front());
        queue_.pop_front();
      }
      const auto range = subscribers_.equal_range(m.first);
      for (auto it = range.first; it != range.second; ++it) it->second(m.second.data(), m.second.size());
    }
    if (handled == 0) advance_us(timeout_us);
    return handled;
  }
  [[nodiscard]] int64_t now_us() const override {
    const std::lock_guard<std::mutex> lock(mutex_);
    return now_us_;
  }
  [[nodiscard]] int64_t wall_us() const override {
    const std::lock_guard<std::mutex> lock(mutex_);
    return now_us_ + wall_offset_us_;
  }
  [[nodiscard]] const std::string& url() const override { return url_; }

 protected:
  void subscribe_raw(const std::string& channel, RawHandler handler) override {
    subscribers_.emplace(channel, std::move(handler));
  }
  int publish_raw(const std::string& channel, const uint8_t* data, std::size_t size) override {
    std::vector<uint8_t> bytes(data, data + size);
    const std::lock_guard<std::mutex> lock(mutex_);
    published_[channel].push_back(bytes);
    queue_.emplace_back(channel, std::move(bytes));
    return 0;
  }

 private:
  mutable std::mutex mutex_;
  int64_t now_us_;
  int64_t wall_offset_us_;
  std::string url_ = "fake://";
  std::deque<std::pair<std::string, std::vector<uint8_t>>> queue_;
  std::map<std::string, std::vector<std::vector<uint8_t>>> published_;
  std::multimap<std::string, RawHandler> subscribers_;
};

}  // namespace lucid
