// SPDX-License-Identifier: MIT
// The board firmware's safety layer, processor in the loop: the real ELF in QEMU
// (scripts/qemu-board), driven over its USART's pty by a test host that speaks the link. What
// the host sees is all there is: TELEMETRY (the force the board commands), STATUS and ACKs.
//   - a CONFIG with a NaN, or with gains the stability check refuses -> NACK, nothing applied;
//   - the host falls silent (a killed bridge: no heartbeat, no sample) -> the board's force is
//     exactly zero within the heartbeat timeout plus the fault ramp, by its own clock;
//   - garbage on the UART is counted (STATUS) and the loop answers the next sample as before;
//   - after the fault nothing re-arms by itself; a RESET and ARM + RUN request do;
//   - the chip reset mid-run (QEMU's monitor: `system_reset`, as a watchdog or a brown-out would)
//     boots again with a new stream id and no CONFIG, at zero force from its first TELEMETRY,
//     and arms again only on request.
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "lucid/controller/supervisor.hpp"
#include "lucid/hw_bridge/config_payload.hpp"
#include "lucid/hw_bridge/serial_port.hpp"
#include "lucid/link/frames.hpp"
#include "testing/process.hpp"

namespace lucid {
namespace {

namespace lk = link;
namespace ctl = controller;
using Clock = std::chrono::steady_clock;

/// The test's end of the link: frames out, frames in (kept by type).
class Host {
 public:
  explicit Host(const std::string& device) {
    std::string error;
    for (int i = 0; i < 100 && !port_.is_open(); ++i) {
      if (!port_.open(device, 2000000, error)) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (!port_.is_open()) ADD_FAILURE() << error;
  }

  template <class P>
  void send(const P& p) {
    uint8_t wire[lk::kMaxWireSize];
    const std::size_t n = lk::encode_frame(p, ++seq_, wire, sizeof wire);
    write_all(wire, n);
  }
  void write_all(const uint8_t* data, std::size_t n) {
    std::size_t done = 0;
    const auto deadline = Clock::now() + std::chrono::seconds(5);
    while (done < n && Clock::now() < deadline) {
      const auto r = port_.write(data + done, n - done);
      done += r.bytes;
      if (r.bytes == 0) pump(1);
    }
    ASSERT_EQ(done, n) << "the board does not read";
  }

  /// Reads for up to `ms` milliseconds.
  void pump(int ms) {
    const auto until = Clock::now() + std::chrono::milliseconds(ms);
    do {
      pollfd p{port_.fd(), POLLIN, 0};
      (void)::poll(&p, 1, 1);
      uint8_t buf[4096];
      for (;;) {
        const auto r = port_.read(buf, sizeof buf);
        if (r.bytes == 0) break;
        for (std::size_t i = 0; i < r.bytes; ++i) {
          if (decoder_.push(buf[i]) != lk::DecodeStatus::kFrame) continue;
          lk::TelemetryPayload t{};
          lk::StatusPayload s{};
          lk::AckPayload a{};
          if (lk::decode_payload(decoder_, t)) telemetry.push_back(t);
          if (lk::decode_payload(decoder_, s)) status.push_back(s);
          if (lk::decode_payload(decoder_, a)) acks.push_back(a);
        }
      }
    } while (Clock::now() < until);
  }

  /// Pumps until `done()` or `ms` milliseconds pass.
  template <class F>
  bool wait_for(F done, int ms) {
    const auto until = Clock::now() + std::chrono::milliseconds(ms);
    while (!done()) {
      if (Clock::now() >= until) return false;
      pump(2);
    }
    return true;
  }

  [[nodiscard]] uint32_t seq() const { return seq_; }
  std::vector<lk::TelemetryPayload> telemetry;
  std::vector<lk::StatusPayload> status;
  std::vector<lk::AckPayload> acks;

 private:
  hw_bridge::SerialPort port_;
  lk::FrameDecoder decoder_{/*join_mid_stream=*/true};
  uint32_t seq_ = 0;
};

class PilSafety : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "lucid-pil-safety-" + std::to_string(::getpid());
    ASSERT_EQ(std::system(("mkdir -p " + dir_).c_str()), 0);
    link_ = dir_ + "/board";
    monitor_ = dir_ + "/monitor";
    ASSERT_EQ(::setenv("LUCID_QEMU_MONITOR", monitor_.c_str(), 1), 0);
    qemu_ = std::make_unique<testing::ChildProcess>(LUCID_QEMU_BOARD, std::vector<std::string>{link_, LUCID_FW_PIL_ELF},
                                                    dir_ + "/qemu.out");
    for (int i = 0; i < 100 && ::access(link_.c_str(), F_OK) != 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_EQ(::access(link_.c_str(), F_OK), 0) << qemu_->output();
    host_ = std::make_unique<Host>(link_);
  }
  void TearDown() override {
    host_.reset();
    if (qemu_) {
      EXPECT_NE(qemu_->stop(10.0), 3) << "the firmware faulted:\n" << qemu_->output();
    }
  }

  /// Heartbeats until the board's handshake STATUS names our session (QEMU notices a new pty
  /// reader only once a second).
  void handshake() {
    lk::HeartbeatPayload h{};
    h.session = kSession;
    ASSERT_TRUE(host_->wait_for(
        [&] {
          host_->send(h);
          host_->pump(20);
          return !host_->status.empty() && host_->status.back().session == kSession;
        },
        5000))
        << "no STATUS for our session";
    EXPECT_EQ(host_->status.back().pil, 1U);
    EXPECT_EQ(host_->status.back().firmware_build, 0x1F500001U);
  }

  /// The configuration lucid-hw-bridge would send for config/bench.toml's defaults, 20 ms
  /// heartbeat timeout, started by request (no autostart).
  static lk::ConfigPayload config() {
    SystemConfig c{};
    lk::ConfigPayload p = hw_bridge::config_payload(c);
    p.autostart = 0;
    return p;
  }

  /// Sends `p`, expects its ACK (kOk or a NACK): the reason.
  lk::AckReason answer_to(const lk::ConfigPayload& p) {
    const std::size_t before = host_->acks.size();
    heartbeat();
    host_->send(p);
    const uint32_t seq = host_->seq();
    // Heartbeats at the bridge's rate (a quarter of the 20 ms timeout): faster ones outrun
    // QEMU's USART (about 10 kB/s) and back up in the pty while the board takes the CONFIG.
    auto last_heartbeat = std::chrono::steady_clock::now();
    EXPECT_TRUE(host_->wait_for(
        [&] {
          for (std::size_t i = before; i < host_->acks.size(); ++i) {
            if (host_->acks[i].acked_seq == seq) return true;
          }
          const auto now = std::chrono::steady_clock::now();
          if (now - last_heartbeat >= std::chrono::milliseconds(5)) {
            last_heartbeat = now;
            heartbeat();
          }
          return false;
        },
        3000));
    for (std::size_t i = before; i < host_->acks.size(); ++i) {
      if (host_->acks[i].acked_seq == seq) return static_cast<lk::AckReason>(host_->acks[i].reason);
    }
    return lk::AckReason::kRateLimited;  // no answer at all
  }

  /// Pumps for `ms` milliseconds with a heartbeat every 5 ms.
  void keepalive(int ms) {
    for (int t = 0; t < ms; t += 5) {
      heartbeat();
      host_->pump(5);
    }
  }

  void heartbeat() {
    lk::HeartbeatPayload h{};
    h.session = kSession;
    host_->send(h);
  }

  void request(lk::RequestAction a, ctl::Mode mode = ctl::Mode::kDisabled) {
    lk::RequestPayload r{};
    r.session = kSession;
    r.client_session = 7;
    r.action = static_cast<uint8_t>(a);
    r.mode = static_cast<uint8_t>(mode);
    host_->send(r);
  }

  /// One sample of a human pushing: the board's law commands a force against it.
  void sample(uint32_t tick) {
    lk::PilSensorPayload s{};
    s.tick = tick;
    s.sensor.xdd_h = 0.5F;
    s.sensor.xdd_r = 0.5F;
    s.sensor.f_i = 2.0F;
    s.sensor.valid = 0xFF;
    s.sensor.fresh = 0xFF;
    host_->send(s);
  }

  /// `n` lockstep ticks (heartbeat every 10): waits for each one's TELEMETRY.
  void run_ticks(uint32_t& tick, int n) {
    for (int i = 0; i < n; ++i, ++tick) {
      if (i % 10 == 0) heartbeat();
      const std::size_t before = host_->telemetry.size();
      sample(tick);
      ASSERT_TRUE(host_->wait_for([&] { return host_->telemetry.size() > before; }, 2000))
          << "no TELEMETRY for tick " << tick;
    }
  }

  /// ARM, then RUN in FULL, past the mode ramp, and the STATUS after it.
  void engage(uint32_t& tick) {
    request(lk::RequestAction::kArm);
    run_ticks(tick, 5);
    request(lk::RequestAction::kRun, ctl::Mode::kFull);
    run_ticks(tick, 400);
    keepalive(150);
  }

  /// The last TELEMETRY in FULL, pushing against the human.
  ::testing::AssertionResult engaged_in_full() const {
    if (host_->telemetry.empty() || host_->status.empty()) return ::testing::AssertionFailure() << "no frames";
    const lk::TelemetryPayload& t = host_->telemetry.back();
    if (t.mode == static_cast<uint8_t>(ctl::Mode::kFull) && std::fabs(t.f_cmd) > 0.05F) {
      return ::testing::AssertionSuccess();
    }
    return ::testing::AssertionFailure() << "mode " << int{t.mode} << ", f_cmd " << t.f_cmd << " N, fault bits "
                                         << t.fault_bits << ", host found silent "
                                         << host_->status.back().pil_host_silent
                                         << " times (a test host held up for 20 ms on a loaded machine)";
  }

  /// Resets the emulated chip through QEMU's monitor (scripts/qemu-board's LUCID_QEMU_MONITOR).
  void reset_chip() {
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    ASSERT_LT(monitor_.size(), sizeof addr.sun_path) << monitor_;
    std::memcpy(addr.sun_path, monitor_.c_str(), monitor_.size() + 1);
    int fd = -1;
    int error = 0;
    for (int i = 0; i < 50 && fd < 0; ++i) {  // a fresh socket per attempt (a failed connect leaves it unspecified)
      fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
      ASSERT_GE(fd, 0) << std::strerror(errno);
      if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0) break;
      error = errno;
      ::close(fd);
      fd = -1;
      keepalive(20);  // the board must not see a silent host meanwhile
    }
    ASSERT_GE(fd, 0) << "no QEMU monitor at " << monitor_ << ": " << std::strerror(error);
    const std::string command = "system_reset\n";
    ASSERT_EQ(::write(fd, command.data(), command.size()), static_cast<ssize_t>(command.size()));
    // Keep the link alive while QEMU takes the command (the board must see no silence before
    // the reset itself), then hang up.
    keepalive(100);
    ::close(fd);
  }

  static constexpr uint32_t kSession = 0xC0FFEEU;
  std::string dir_, link_, monitor_;
  std::unique_ptr<testing::ChildProcess> qemu_;
  std::unique_ptr<Host> host_;
};

TEST_F(PilSafety, BadConfigIsRefusedAndSilenceZeroesTheForceAndOnlyARequestReArms) {
  handshake();
  // A NaN, and gains whose closed loop is unstable: NACKed, nothing applied.
  lk::ConfigPayload nan = config();
  nan.kp_force = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(answer_to(nan), lk::AckReason::kNonFinite);
  lk::ConfigPayload unstable = config();
  unstable.kp_acc_kg = -50.0F * unstable.robot_mass_kg;
  EXPECT_EQ(answer_to(unstable), lk::AckReason::kUnstable);
  host_->pump(50);
  ASSERT_FALSE(host_->status.empty());
  EXPECT_EQ(host_->status.back().config_fingerprint, 0U) << "a refused CONFIG must not be applied";

  const lk::ConfigPayload good = config();
  ASSERT_EQ(answer_to(good), lk::AckReason::kOk);
  uint32_t tick = 0;
  run_ticks(tick, 20);
  engage(tick);
  ASSERT_TRUE(engaged_in_full()) << "the law should push against the human";

  // Garbage between the frames: counted, and every sample after it is answered as before.
  // (In chunks of 16 bytes: QEMU's USART takes about 10 kB/s, and a heartbeat queued behind
  // 3 kB of garbage would arrive after the 20 ms heartbeat timeout - a fault, rightly.)
  std::mt19937 rng(11);
  std::vector<uint8_t> junk(16);
  for (int chunk = 0; chunk < 100; ++chunk) {
    for (auto& b : junk) b = static_cast<uint8_t>(rng());
    host_->write_all(junk.data(), junk.size());
    run_ticks(tick, 1);
  }
  run_ticks(tick, 30);
  keepalive(150);  // the next STATUS (heartbeats meanwhile: a silent host would fault the board)
  const lk::StatusPayload after_junk = host_->status.back();
  EXPECT_GT(after_junk.crc_errors + after_junk.cobs_errors + after_junk.length_errors, 0U);
  EXPECT_EQ(host_->telemetry.back().mode, static_cast<uint8_t>(ctl::Mode::kFull))
      << "garbage disturbed the loop: fault bits " << host_->telemetry.back().fault_bits << ", host silent "
      << after_junk.pil_host_silent << " times, heartbeat misses " << after_junk.heartbeat_misses;

  // The host falls silent: no heartbeat, no sample. By the board's clock (sample_time_us) the
  // force is exactly zero within the heartbeat timeout plus the fault ramp (+ one tick).
  run_ticks(tick, 5);  // the last sign of life is a sample: its time is the silence's start
  const uint32_t last_sample_us = host_->telemetry.back().sample_time_us;
  const std::size_t before_silence = host_->telemetry.size();
  const auto silent_from = Clock::now();
  ASSERT_TRUE(host_->wait_for(
      [&] {
        return host_->telemetry.size() > before_silence && host_->telemetry.back().f_cmd == 0.0F &&
               host_->telemetry.back().mode == static_cast<uint8_t>(ctl::Mode::kFault);
      },
      3000))
      << "the force did not reach zero";
  const double wall_ms = std::chrono::duration<double, std::milli>(Clock::now() - silent_from).count();
  uint32_t zero_at_us = 0;
  for (std::size_t i = before_silence; i < host_->telemetry.size(); ++i) {
    if (host_->telemetry[i].f_cmd == 0.0F) {
      zero_at_us = host_->telemetry[i].sample_time_us;
      break;
    }
  }
  const double bound_ms =
      1e3 * (static_cast<double>(good.heartbeat_timeout_s) + static_cast<double>(good.fault_ramp_s)) + 0.2;
  const double board_ms = static_cast<double>(zero_at_us - last_sample_us) * 1e-3;
  std::printf(
      "host silent -> zero force after %.2f ms of board time (bound %.2f ms: heartbeat timeout %.0f ms + "
      "fault ramp %.0f ms + a tick); %.0f ms of wall time to see it here\n",
      board_ms, bound_ms, 1e3 * static_cast<double>(good.heartbeat_timeout_s),
      1e3 * static_cast<double>(good.fault_ramp_s), wall_ms);
  EXPECT_LE(board_ms, bound_ms);
  EXPECT_GT(board_ms, 1e3 * static_cast<double>(good.heartbeat_timeout_s) * 0.9) << "zeroed before the timeout";

  // Back, heartbeats and samples: it stays in FAULT at zero force until a RESET, then stays
  // DISABLED until ARM + RUN.
  handshake();
  run_ticks(tick, 300);
  EXPECT_EQ(host_->telemetry.back().mode, static_cast<uint8_t>(ctl::Mode::kFault));
  EXPECT_EQ(host_->telemetry.back().f_cmd, 0.0F);
  request(lk::RequestAction::kReset);
  run_ticks(tick, 300);
  EXPECT_EQ(host_->telemetry.back().mode, static_cast<uint8_t>(ctl::Mode::kDisabled)) << "re-armed by itself";
  EXPECT_EQ(host_->telemetry.back().f_cmd, 0.0F);
  engage(tick);
  EXPECT_TRUE(engaged_in_full());
}

TEST_F(PilSafety, AChipResetMidRunBootsUnconfiguredAtZeroForceAndArmsOnlyOnRequest) {
  handshake();
  const lk::ConfigPayload good = config();
  ASSERT_EQ(answer_to(good), lk::AckReason::kOk);
  uint32_t tick = 0;
  run_ticks(tick, 20);
  engage(tick);
  ASSERT_TRUE(engaged_in_full());
  const lk::StatusPayload engaged = host_->status.back();
  ASSERT_NE(engaged.config_fingerprint, 0U);

  reset_chip();
  // The booted board: a STATUS with an uptime below the old one's (the old board's only grew;
  // the new one's starts near 0), for our session once it hears our heartbeats again.
  ASSERT_TRUE(host_->wait_for(
      [&] {
        heartbeat();
        host_->pump(20);
        return !host_->status.empty() && host_->status.back().uptime_ms < engaged.uptime_ms &&
               host_->status.back().session == kSession;
      },
      10000))
      << "the board did not come back after the reset:\n"
      << qemu_->output();
  const lk::StatusPayload booted = host_->status.back();
  EXPECT_NE(booted.stream_id, engaged.stream_id) << "a host cannot tell the reset board from the old one";
  EXPECT_EQ(booted.config_fingerprint, 0U) << "a reset board must hold no CONFIG";
  EXPECT_EQ(booted.mode, static_cast<uint8_t>(ctl::Mode::kDisabled));
  EXPECT_EQ(booted.faults, 0U);

  // From its first TELEMETRY of the new stream the force is exactly zero, with or without a
  // CONFIG, until ARM + RUN.
  const std::size_t first_new = host_->telemetry.size();
  run_ticks(tick, 50);
  ASSERT_EQ(answer_to(good), lk::AckReason::kOk);
  run_ticks(tick, 300);
  int new_stream = 0;
  for (std::size_t i = 0; i < host_->telemetry.size(); ++i) {
    const lk::TelemetryPayload& t = host_->telemetry[i];
    if (t.stream_id != booted.stream_id) {
      EXPECT_LT(i, first_new) << "a frame of the old stream after the new one's first";
      continue;
    }
    ++new_stream;
    ASSERT_EQ(t.f_cmd, 0.0F) << "frame " << i << " of the reset board";
    ASSERT_EQ(t.mode, static_cast<uint8_t>(ctl::Mode::kDisabled)) << "frame " << i << ": re-armed by itself";
  }
  EXPECT_GE(new_stream, 350);
  engage(tick);
  EXPECT_TRUE(engaged_in_full());
}

}  // namespace
}  // namespace lucid
