// SPDX-License-Identifier: MIT
#include "lucid/tools/logger_sync.hpp"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>

#include "lucid/common/config_error.hpp"
#include "lucid/tools/lcm_log.hpp"
#include "lucid/tools/run_info.hpp"

namespace lucid::tools {

pid_t start_logger(const std::string& shim, const std::string& url, const std::string& channels,
                   const std::string& path) {
  const std::string url_arg = "--lcm-url=" + url;
  const std::string channel_arg = "--channel=" + channels;
  const bool preload = std::filesystem::exists(shim);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw ConfigError("record: cannot start lcm-logger (fork failed)");
  if (pid == 0) {
    // The recorder's stop handlers would swallow the death signal until exec: default first.
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    setpgid(0, 0);
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(1);  // the recorder died before the line above
    if (preload) setenv("LD_PRELOAD", shim.c_str(), 1);
    // Its short -l option is broken in 1.3.1: --lcm-url= only.
    execlp("lcm-logger", "lcm-logger", "--quiet", "--append", url_arg.c_str(), channel_arg.c_str(), path.c_str(),
           static_cast<char*>(nullptr));
    std::fprintf(stderr, "lucid record: cannot run lcm-logger (install liblcm-bin: scripts/setup)\n");
    _exit(127);
  }
  return pid;
}

std::string describe_exit(int status) {
  if (WIFSIGNALED(status)) return "killed by signal " + std::to_string(WTERMSIG(status));
  return "status " + std::to_string(WEXITSTATUS(status));
}

void stop_logger(pid_t pid, int& status) {
  if (waitpid(pid, &status, WNOHANG) != 0) return;
  kill(pid, SIGINT);
  const auto deadline = std::chrono::steady_clock::now() + kLoggerStopLimit;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      std::fprintf(stderr, "lucid record: lcm-logger did not stop on SIGINT within %lld s: killing it\n",
                   static_cast<long long>(kLoggerStopLimit.count()));
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return;
    }
    std::this_thread::sleep_for(kPollInterval);
  }
}

std::string await_logger(Bus& bus, const std::string& channel, const run_info_t& info, const std::string& path,
                         const std::function<bool()>& logger_alive, const std::function<bool()>& stop) {
  const auto start = std::chrono::steady_clock::now();
  while (!stop()) {
    if (!logger_alive()) return "exited";
    bus.publish(channel, info);
    for (auto waited = std::chrono::milliseconds(0); waited < kRepublishInterval; waited += kPollInterval) {
      std::this_thread::sleep_for(kPollInterval);  // (the logger flushes every 100 ms)
      if (run_info_events(path) >= 2) return "";
    }
    if (std::chrono::steady_clock::now() - start > kListenLimit) {
      return "did not log the run record within " + std::to_string(kListenLimit.count()) + " s";
    }
  }
  return "";
}

int64_t count_events(const std::string& path) {
  LogReader r(path);
  r.copy_data(false);  // counting: no copy of every message (a 10 min log is 2.4 GB)
  LogEvent ev;
  int64_t events = 0;
  while (r.next(ev)) ++events;
  return events;
}

bool appears_after(const std::string& path, const std::vector<uint8_t>& needle, std::streamoff& from) {
  std::ifstream in(path, std::ios::binary);
  if (!in || needle.empty()) return false;
  in.seekg(from);
  const std::vector<char> tail((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto* first = reinterpret_cast<const uint8_t*>(tail.data());
  const auto* last = first + tail.size();
  if (std::search(first, last, needle.begin(), needle.end()) != last) return true;
  const auto keep = static_cast<std::streamoff>(std::min(tail.size(), needle.size() - 1));
  from += static_cast<std::streamoff>(tail.size()) - keep;
  return false;
}

std::string drain_logger(Bus& bus, const std::string& channel, const run_info_t& closing, const std::string& path,
                         const std::function<bool()>& logger_alive, const std::function<bool()>& abort,
                         DrainLimits limits) {
  std::vector<uint8_t> needle(static_cast<std::size_t>(closing.getEncodedSize()));
  (void)closing.encode(needle.data(), 0, static_cast<int>(needle.size()));
  std::error_code ec;
  auto size = std::filesystem::file_size(path, ec);
  if (ec) size = 0;
  auto from = static_cast<std::streamoff>(size);
  const auto start = std::chrono::steady_clock::now();
  auto grown_at = start, published_at = start;
  bus.publish(channel, closing);
  const auto ms = [](std::chrono::milliseconds d) { return std::to_string(d.count()) + " ms"; };
  while (logger_alive()) {
    std::this_thread::sleep_for(kPollInterval);
    if (appears_after(path, needle, from)) return "";
    if (abort()) return "stopped at once by a second stop signal";
    const auto now = std::chrono::steady_clock::now();
    const auto new_size = std::filesystem::file_size(path, ec);
    if (!ec && new_size != size) {
      size = new_size;
      grown_at = now;
    }
    if (now - grown_at > limits.stall) return "the log did not grow for " + ms(limits.stall);
    if (now - start > limits.limit) return "it was still writing older messages after " + ms(limits.limit);
    if (now - published_at > kRepublishInterval) {
      bus.publish(channel, closing);
      published_at = now;
    }
  }
  return "lcm-logger exited";
}

}  // namespace lucid::tools
