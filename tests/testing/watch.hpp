// SPDX-License-Identifier: MIT
#pragma once
// For system tests: records every channel of one process set (SENSOR, ESTIMATE, COMMAND,
// SIM_TRUTH, CONTROLLER_STATUS) on a thread of its own, and publishes what a test forges.

#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/controller_status_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <lucid/sim_truth_t.hpp>
#include <map>
#include <mutex>
#include <string>
#include <thread>

#include "lucid/common/bus.hpp"
#include "testing/request_key.hpp"

namespace lucid::testing {

inline void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

/// Records every channel of one process set on its own thread; publishes forgeries.
class Watch {
 public:
  /// Also makes the test process's throwaway key (testing/request_key.hpp), before the test
  /// starts any process: they find it in $LUCID_KEY_FILE.
  explicit Watch(const std::string& url) : key_(throwaway_key()), bus_(url), raw_(url) {
    bus_.subscribe<sensor_sample_t>("SENSOR", [this](const sensor_sample_t& s) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (s.stream_id == stream_id_ || stream_id_ == 0) {
        stream_id_ = s.stream_id;
        sample_ = s;
      }
      sample_hook_(s);
    });
    bus_.subscribe<estimate_t>("ESTIMATE", [this](const estimate_t& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      estimate_ = e;
    });
    bus_.subscribe<actuator_cmd_t>("COMMAND", [this](const actuator_cmd_t& c) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (c.source_id == 0) return;  // a replay's output, not a controller's
      commands_[c.seq] = c;
      command_ = c;
    });
    bus_.subscribe<sim_truth_t>("SIM_TRUTH", [this](const sim_truth_t& t) {
      std::lock_guard<std::mutex> lock(mutex_);
      truth_[t.seq] = t;
    });
    bus_.subscribe<controller_status_t>("CONTROLLER_STATUS", [this](const controller_status_t& s) {
      std::lock_guard<std::mutex> lock(mutex_);
      status_ = s;
    });
    bus_.subscribe<controller_status_t>("CONTROLLER_STATUS", [this](const controller_status_t& s) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (s.request_id != 0) by_request_[s.request_id] = s;
    });
    thread_ = std::thread([this] {
      while (!stop_) bus_.handle_for(5000);
    });
  }
  ~Watch() {
    stop_ = true;
    thread_.join();
  }
  template <class Msg>
  void publish(const std::string& channel, const Msg& m) {
    bus_.publish(channel, m);
  }
  /// A request as an operator sends it: stamped now and signed with the throwaway key.
  template <class Msg>
  void request(Msg r, const std::string& channel = "CONTROLLER_REQUEST") {
    r.utime = wall_utime();
    bus_.publish(channel, signed_request(r, channel, key_.key));
  }
  void publish_raw(const std::string& channel, const std::string& bytes) {
    raw_.publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
  }
  /// Runs `hook` on the listener thread for every sample (under the lock).
  void on_sample(std::function<void(const sensor_sample_t&)> hook) {
    std::lock_guard<std::mutex> lock(mutex_);
    sample_hook_ = std::move(hook);
  }
  sensor_sample_t sample() {
    std::lock_guard<std::mutex> lock(mutex_);
    return sample_;
  }
  estimate_t estimate() {
    std::lock_guard<std::mutex> lock(mutex_);
    return estimate_;
  }
  actuator_cmd_t command() {
    std::lock_guard<std::mutex> lock(mutex_);
    return command_;
  }
  controller_status_t status() {
    std::lock_guard<std::mutex> lock(mutex_);
    return status_;
  }
  std::map<int64_t, actuator_cmd_t> commands() {
    std::lock_guard<std::mutex> lock(mutex_);
    return commands_;
  }
  /// The status that answered request `id` (utime 0: none yet).
  controller_status_t answer(int64_t id) {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = by_request_.find(id);
    return it == by_request_.end() ? controller_status_t{} : it->second;
  }
  std::map<int64_t, sim_truth_t> truth() {
    std::lock_guard<std::mutex> lock(mutex_);
    return truth_;
  }
  bool wait_for(const std::function<bool()>& pred, double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      if (pred()) return true;
      sleep_s(0.005);
    }
    return false;
  }
  /// Waits until `pred(last command)` holds; false after `timeout_s`.
  template <class Pred>
  bool wait_for_command(Pred pred, double timeout_s) {
    return wait_for([&] { return pred(command()); }, timeout_s);
  }
  /// Running in FULL with real force past `seq`.
  bool wait_full(int64_t seq, double timeout_s = 60.0) {
    return wait_for(
        [&] {
          const auto c = command();
          return c.mode == actuator_cmd_t::MODE_FULL && c.seq > seq && std::fabs(c.f_r) > 0.5;
        },
        timeout_s);
  }

 private:
  const ThrowawayKey& key_;
  LcmBus bus_;
  lcm::LCM raw_;
  std::mutex mutex_;
  int64_t stream_id_ = 0;
  sensor_sample_t sample_{};
  estimate_t estimate_{};
  actuator_cmd_t command_{};
  controller_status_t status_{};
  std::map<int64_t, actuator_cmd_t> commands_;
  std::map<int64_t, sim_truth_t> truth_;
  std::map<int64_t, controller_status_t> by_request_;
  std::function<void(const sensor_sample_t&)> sample_hook_ = [](const sensor_sample_t&) {};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace lucid::testing
