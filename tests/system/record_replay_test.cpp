// SPDX-License-Identifier: MIT
// A lab's day over the real processes: scripts/sim records a lockstep run through `lucid
// record`; the log starts with its run record; `lucid replay --controller` with the recorded
// configuration reproduces every recorded estimate and command exactly; `lucid metrics` agrees
// with the plant simulator's own summary; republishing never sends command types unless
// --allow-commands is given; a stop right after a burst still logs all of it.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/run_info_t.hpp>
#include <lucid/sensor_sample_t.hpp>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "lucid/common/bus.hpp"
#include "lucid/tools/decoded_log.hpp"
#include "lucid/tools/lcm_log.hpp"
#include "testing/process.hpp"

namespace lucid {
namespace {

using testing::ChildProcess;

/// f_i (estimates) or f_r (commands) by seq for one channel.
std::map<int64_t, double> by_seq(const std::string& log, const std::string& channel, const std::string& field) {
  tools::DecodedLogReader r(log);
  tools::DecodedEvent e;
  std::map<int64_t, double> out;
  while (r.next(e)) {
    if (e.event.channel == channel)
      out.emplace(static_cast<int64_t>(tools::field_value(e, "seq")), tools::field_value(e, field));
  }
  return out;
}

/// Every message of type Msg on `channel`, by seq (the first of a seq: lockstep retries repeat it).
template <class Msg>
std::map<int64_t, Msg> typed_by_seq(const std::string& log, const std::string& channel) {
  tools::LogReader r(log);
  tools::LogEvent ev;
  std::map<int64_t, Msg> out;
  while (r.next(ev)) {
    Msg m{};
    if (ev.channel == channel && m.decode(ev.bytes, 0, static_cast<int>(ev.size)) == static_cast<int>(ev.size)) {
      out.emplace(m.seq, m);
    }
  }
  return out;
}

/// The encoded bytes of `m` with the fields that name the publisher, not the result (its
/// clock and its id), set to `like`'s.
template <class Msg>
std::vector<uint8_t> result_bytes(Msg m, const Msg& like) {
  m.utime = like.utime;
  m.source_id = like.source_id;
  std::vector<uint8_t> b(static_cast<std::size_t>(m.getEncodedSize()));
  (void)m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

/// A recorded 1 s lockstep run per test. ctest runs every test in its own process, in
/// parallel: each records its own log on its own port (a shared fixture would be recorded by
/// every process at once).
class RecordReplay : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    const std::map<std::string, int> ports = {
        {"TheLogStartsWithItsRunRecord", 17480},
        {"ReplayWithTheRecordedConfigurationReproducesEveryEstimateAndCommand", 17483},
        {"MetricsAgreeWithThePlantSimulatorsSummary", 17484},
        {"RepublishingWithholdsCommandTypesUnlessAllowed", 17485}};
    ASSERT_EQ(ports.count(name), 1U) << name << " needs a port of its own";
    dir_ = ::testing::TempDir() + "/record_replay_" + name;
    std::filesystem::create_directories(dir_);
    log_ = dir_ + "/run.lcmlog";
    ChildProcess sim(
        "/bin/bash",
        {std::string(LUCID_SOURCE_DIR) + "/scripts/sim", "--lockstep", "--duration", "1", "--seed", "3", "--port",
         std::to_string(ports.at(name)), "--quiet", "--log", log_, "--summary", dir_ + "/plant.json",
         // not the default: only a replay that takes the recorded configuration matches
         "--set", "estimator.human_force_rate_std_n_per_s=80"},
        dir_ + "/sim.out");
    ASSERT_EQ(sim.wait(120.0), 0) << sim.output();
  }
  std::string dir_, log_;
};

TEST_F(RecordReplay, TheLogStartsWithItsRunRecord) {
  tools::LogReader raw(log_);
  tools::LogEvent first;
  ASSERT_TRUE(raw.next(first));
  EXPECT_EQ(first.channel, "RUN_INFO");
  EXPECT_EQ(first.number, 0);
  tools::DecodedLogReader r(log_);
  tools::DecodedEvent e;
  ASSERT_TRUE(r.next(e));
  ASSERT_NE(r.run_info(), nullptr);
  const auto text = [&](const char* f) {
    return e.message[static_cast<std::size_t>(e.type->field_index(f))].text.at(0);
  };
  EXPECT_NE(text("config_toml").find("autostart = true"), std::string::npos);  // scripts/sim's setting
  EXPECT_NE(text("config_toml").find("[estimator]"), std::string::npos);
  EXPECT_FALSE(text("git_revision").empty());
  EXPECT_NE(text("tool").find("lucid record"), std::string::npos);
  const auto& fps = e.message[static_cast<std::size_t>(e.type->field_index("type_fingerprints"))].integer;
  EXPECT_EQ(fps.size(), tools::LcmTypeRegistry::embedded().types().size());
  while (r.next(e)) {
  }
  for (const auto& p : r.problems()) ADD_FAILURE() << p;  // same types: nothing to report
  EXPECT_GT(r.channels().at("SENSOR").decoded, 4999);
}

TEST_F(RecordReplay, ReplayWithTheRecordedConfigurationReproducesEveryEstimateAndCommand) {
  const std::string out = dir_ + "/replayed.lcmlog";
  ChildProcess p(LUCID_EXE, {"replay", log_, "--controller", "-o", out}, dir_ + "/replay.out");
  ASSERT_EQ(p.wait(60.0), 0) << p.output();
  EXPECT_NE(p.output().find("configuration from the log's RUN_INFO"), std::string::npos) << p.output();
  // Every field of every estimate and command, bit for bit (status bits, flags, the filter
  // state and covariance, the stream identity), except who published it and when.
  const auto est = typed_by_seq<estimate_t>(out, "ESTIMATE");
  const auto rep = typed_by_seq<estimate_t>(out, "REPLAY_ESTIMATE");
  ASSERT_EQ(rep.size(), 5000U);
  ASSERT_EQ(est.size(), 5000U);
  for (const auto& [seq, e] : rep)
    ASSERT_EQ(result_bytes(e, est.at(seq)), result_bytes(est.at(seq), est.at(seq))) << seq;
  const auto cmd = typed_by_seq<actuator_cmd_t>(out, "COMMAND");
  const auto rcmd = typed_by_seq<actuator_cmd_t>(out, "REPLAY_COMMAND");
  ASSERT_EQ(rcmd.size(), 5000U);
  for (const auto& [seq, c] : rcmd)
    ASSERT_EQ(result_bytes(c, cmd.at(seq)), result_bytes(cmd.at(seq), cmd.at(seq))) << seq;
  const auto rep_f_i = by_seq(out, "REPLAY_ESTIMATE", "f_i");
  // --new-only: the same new estimates, the recorded run record, and no copy of the input.
  const std::string slim = dir_ + "/new_only.lcmlog";
  ChildProcess only(LUCID_EXE, {"replay", log_, "--new-only", "-o", slim}, dir_ + "/replay_new_only.out");
  ASSERT_EQ(only.wait(60.0), 0) << only.output();
  const auto channel_counts = [](const std::string& log) {
    tools::DecodedLogReader r(log);
    tools::DecodedEvent e;
    std::map<std::string, int> events;
    while (r.next(e)) ++events[e.event.channel];
    EXPECT_NE(r.run_info(), nullptr) << log;  // the recorded one: the log's first event
    return events;
  };
  // lucid record writes its record, and the logger records it again from the bus.
  const int recorded_run_infos = channel_counts(log_).at("RUN_INFO");
  EXPECT_EQ(channel_counts(slim),
            (std::map<std::string, int>{
                {"RUN_INFO", recorded_run_infos}, {"REPLAY_RUN_INFO", 1}, {"REPLAY_ESTIMATE", 5000}}));
  EXPECT_EQ(by_seq(slim, "REPLAY_ESTIMATE", "f_i"), rep_f_i);
  EXPECT_LT(std::filesystem::file_size(slim), std::filesystem::file_size(out) / 3);
  // Without the recorded configuration (bench.toml's 50 N/sqrt(s)) the estimates differ.
  const std::string out1 = dir_ + "/ignored.lcmlog";
  ChildProcess i(LUCID_EXE, {"replay", log_, "--ignore-recorded-config", "-o", out1}, dir_ + "/replay1.out");
  ASSERT_EQ(i.wait(60.0), 0) << i.output();
  const auto ign = by_seq(out1, "REPLAY_ESTIMATE", "f_i");
  ASSERT_EQ(ign.size(), 5000U);
  EXPECT_NE(ign.at(4000), est.at(4000).f_i);
  // Another model over the same samples: a different, still sane estimate.
  const std::string out2 = dir_ + "/adaptive.lcmlog";
  ChildProcess q(LUCID_EXE, {"replay", log_, "--estimator.model", "adaptive", "-o", out2}, dir_ + "/replay2.out");
  ASSERT_EQ(q.wait(60.0), 0) << q.output();
  const auto ada = by_seq(out2, "REPLAY_ESTIMATE", "f_i");
  const auto model = by_seq(out2, "REPLAY_ESTIMATE", "model");
  ASSERT_EQ(ada.size(), 5000U);
  EXPECT_EQ(model.at(100), 3.0);  // MODEL_EKF
  double sum_sq = 0;
  int n = 0;
  for (const auto& [seq, f] : ada) {
    if (seq < 2500) continue;  // after its convergence
    sum_sq += (f - est.at(seq).f_i) * (f - est.at(seq).f_i);
    ++n;
  }
  const double rms = std::sqrt(sum_sq / n);
  EXPECT_GT(rms, 1e-6);
  EXPECT_LT(rms, 2.0);
}

TEST_F(RecordReplay, MetricsAgreeWithThePlantSimulatorsSummary) {
  const std::string json = dir_ + "/metrics.json";
  ChildProcess p(LUCID_EXE, {"metrics", log_, "--json", json}, dir_ + "/metrics.out");
  ASSERT_EQ(p.wait(60.0), 0) << p.output();
  const std::string m = testing::read_file(json);
  const std::string plant = testing::read_file(dir_ + "/plant.json");
  for (const char* key : {"rms_f_i_n", "rms_f_h_n", "estimate_rmse_n", "estimate_max_abs_error_n"}) {
    const double a = testing::json_number(m, key), b = testing::json_number(plant, key);
    EXPECT_NEAR(a, b, 1e-6 * std::fabs(b)) << key << "\n" << m;
  }
  EXPECT_EQ(testing::json_number(m, "samples_without_command"), 0.0) << m;
  EXPECT_EQ(testing::json_number(m, "seq_SENSOR_lost"), 0.0) << m;
  EXPECT_EQ(testing::json_number(m, "latency_samples"), 5000.0) << m;
  EXPECT_EQ(testing::json_number(m, "deadline_us"), 200.0) << m;  // from the recorded loop rate
}

/// Counts what arrives per channel on `url` while `body` runs.
std::map<std::string, int> listen(const std::string& url, const std::function<void()>& body) {
  lcm::LCM lcm(lcm_url_with_buffers(url));
  EXPECT_TRUE(lcm.good());
  struct Counter {
    std::mutex m;
    std::map<std::string, int> n;
    void handle(const lcm::ReceiveBuffer*, const std::string& channel) {
      const std::lock_guard<std::mutex> lock(m);
      ++n[channel];
    }
  } counter;
  lcm::Subscription* sub = lcm.subscribe(".*", &Counter::handle, &counter);
  sub->setQueueCapacity(100000);
  std::atomic<bool> done{false};
  std::thread t([&] {
    while (!done) lcm.handleTimeout(20);
  });
  body();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  done = true;
  t.join();
  const std::lock_guard<std::mutex> lock(counter.m);
  return counter.n;
}

TEST_F(RecordReplay, RepublishingWithholdsCommandTypesUnlessAllowed) {
  const std::string url = testing::lcm_url_for_port(17481);
  const auto without = listen(url, [&] {
    ChildProcess p(LUCID_EXE, {"replay", log_, "--controller", "--speed", "4", "--no-output", "--lcm-url", url},
                   dir_ + "/republish.out");
    ASSERT_EQ(p.wait(60.0), 0) << p.output();
    EXPECT_NE(p.output().find("events on COMMAND (a command type"), std::string::npos) << p.output();
    EXPECT_NE(p.output().find("withheld 5000 events on REPLAY_COMMAND (a command type"), std::string::npos)
        << p.output();
  });
  // UDP may drop some at this rate; the point is what arrives and what never does.
  EXPECT_GT(without.count("SENSOR") ? without.at("SENSOR") : 0, 2500);
  EXPECT_GT(without.count("REPLAY_ESTIMATE") ? without.at("REPLAY_ESTIMATE") : 0, 2500);
  EXPECT_EQ(without.count("COMMAND"), 0U);
  EXPECT_EQ(without.count("REPLAY_COMMAND"), 0U);
  const auto with = listen(url, [&] {
    ChildProcess p(LUCID_EXE, {"replay", log_, "--speed", "4", "--no-output", "--lcm-url", url, "--allow-commands"},
                   dir_ + "/republish2.out");
    ASSERT_EQ(p.wait(60.0), 0) << p.output();
  });
  EXPECT_GT(with.count("COMMAND") ? with.at("COMMAND") : 0, 2500);
}

TEST(Record, RefusesToOverwriteALog) {
  const std::string log = ::testing::TempDir() + "/record_exists.lcmlog";
  std::ofstream(log) << "x";
  ChildProcess p(LUCID_EXE, {"record", "-o", log, "--lcm-url", testing::lcm_url_for_port(17482)},
                 ::testing::TempDir() + "/record_exists.out");
  EXPECT_EQ(p.wait(30.0), 2);
  EXPECT_NE(p.output().find("exists (give --force to overwrite"), std::string::npos) << p.output();
}

// A loaded machine lets lcm-logger fall behind; a stop must not cut off what it still holds.
// The queue shim's test seam delays each message 300 us in the logger, so a 2000-message burst
// is about 0.6 s behind when the stop comes: every message must still be in the log, followed
// by the closing run record (the last event: nothing else publishes on this port).
TEST(Record, AStopRightAfterABurstStillLogsEveryMessageThenTheClosingRecord) {
  const std::string dir = ::testing::TempDir() + "/record_drain";
  std::filesystem::create_directories(dir);
  const std::string log = dir + "/burst.lcmlog", url = testing::lcm_url_for_port(17486);
  ASSERT_EQ(setenv("LUCID_LCM_HANDLER_DELAY_US", "300", 1), 0);
  ChildProcess rec(LUCID_EXE, {"record", "-o", log, "--force", "--lcm-url", url}, dir + "/record.out");
  ASSERT_EQ(unsetenv("LUCID_LCM_HANDLER_DELAY_US"), 0);
  for (int i = 0; i < 300 && rec.output().find("lucid record: recording") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_NE(rec.output().find("lucid record: recording"), std::string::npos) << rec.output();
  // Paced (100 messages per 5 ms, 20 k msgs/s as lucid's loop) so that no socket overflows on a
  // loaded machine: the backlog builds in the logger's queue, behind the delayed handler.
  constexpr int kBurst = 2000, kChunk = 100;
  {
    LcmBus bus(url);
    for (int seq = 0; seq < kBurst; ++seq) {
      sensor_sample_t s{};
      s.seq = seq;
      bus.publish("SENSOR", s);
      if ((seq + 1) % kChunk == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  ASSERT_EQ(rec.stop(90.0), 0) << rec.output();
  EXPECT_EQ(rec.output().find("may lack"), std::string::npos) << rec.output();
  tools::LogReader r(log);
  tools::LogEvent ev;
  std::vector<int> seen(kBurst, 0);
  std::string last_channel, last_tool;
  while (r.next(ev)) {
    last_channel = ev.channel;
    sensor_sample_t s{};
    if (ev.channel == "SENSOR" && s.decode(ev.bytes, 0, static_cast<int>(ev.size)) == static_cast<int>(ev.size) &&
        s.seq >= 0 && s.seq < kBurst) {
      ++seen[static_cast<std::size_t>(s.seq)];
    }
    run_info_t info{};
    if (ev.channel == "RUN_INFO" && info.decode(ev.bytes, 0, static_cast<int>(ev.size)) > 0) last_tool = info.tool;
  }
  EXPECT_EQ(std::count(seen.begin(), seen.end(), 1), kBurst)
      << "seq 0 seen " << seen.front() << "x, seq " << kBurst - 1 << " seen " << seen.back() << "x";
  EXPECT_EQ(last_channel, "RUN_INFO");
  EXPECT_NE(last_tool.find("(closing record)"), std::string::npos) << last_tool;
}

/// The pid of the lcm-logger writing `log` (a child of lucid record), or -1.
pid_t logger_writing(const std::string& log) {
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmdline = testing::read_file(entry.path().string() + "/cmdline");
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (cmdline.rfind("lcm-logger ", 0) == 0 && cmdline.find(log) != std::string::npos) return std::stoi(name);
  }
  return -1;
}

/// True when this process may size a socket's receive buffer beyond net.core.rmem_max.
bool may_force_receive_buffers() {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  int bytes = 1 << 24;
  const bool ok = fd >= 0 && setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &bytes, sizeof bytes) == 0;
  if (fd >= 0) close(fd);
  return ok;
}

/// lcm-logger stopped for 1 s (a loaded machine) while 8000 messages (over 4 MiB of kernel
/// buffer) arrive: the queue shim's 16 MiB receive buffer holds them all. The logger, a child
/// of lucid record, inherits SO_RCVBUFFORCE's permission from this test; without it the shim
/// cannot force the size and the check does not apply.
TEST(Record, ALoggerStalledForASecondLosesNothingOfABurst) {
  if (!may_force_receive_buffers()) GTEST_SKIP() << "SO_RCVBUFFORCE is not permitted here (no CAP_NET_ADMIN)";
  const std::string dir = ::testing::TempDir() + "/record_stall";
  std::filesystem::create_directories(dir);
  const std::string log = dir + "/stall.lcmlog", url = testing::lcm_url_for_port(17487);
  ChildProcess rec(LUCID_EXE, {"record", "-o", log, "--force", "--lcm-url", url}, dir + "/record.out");
  for (int i = 0; i < 300 && rec.output().find("lucid record: recording") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_NE(rec.output().find("lucid record: recording"), std::string::npos) << rec.output();
  const pid_t logger = logger_writing(log);
  ASSERT_GT(logger, 0) << "no lcm-logger writing " << log;
  constexpr int kBurst = 8000;
  ASSERT_EQ(kill(logger, SIGSTOP), 0);
  struct Resume {  // a failed assertion must not leave a stopped logger behind
    pid_t pid;
    ~Resume() { kill(pid, SIGCONT); }
  } resume{logger};
  {
    LcmBus bus(url);
    for (int seq = 0; seq < kBurst; ++seq) {
      sensor_sample_t s{};
      s.seq = seq;
      bus.publish("SENSOR", s);
    }
  }
  std::this_thread::sleep_for(std::chrono::seconds(1));
  ASSERT_EQ(kill(logger, SIGCONT), 0);
  ASSERT_EQ(rec.stop(60.0), 0) << rec.output();
  tools::LogReader r(log);
  tools::LogEvent ev;
  int sensor = 0;
  while (r.next(ev)) sensor += ev.channel == "SENSOR";
  EXPECT_EQ(sensor, kBurst) << rec.output();
}

}  // namespace
}  // namespace lucid
