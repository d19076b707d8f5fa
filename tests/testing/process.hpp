// SPDX-License-Identifier: MIT
#pragma once
// Starts a real lucid process for system tests, captures its output, stops it with SIGINT.

#include <sys/types.h>

#include <string>
#include <vector>

namespace lucid::testing {

class ChildProcess {
 public:
  ChildProcess(const std::string& exe, const std::vector<std::string>& args, const std::string& output_file);
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  ~ChildProcess();

  /// Waits up to timeout_s for the process to exit; returns its exit code, or -1 on timeout
  /// (the process is then killed), or 128 + signal.
  int wait(double timeout_s);
  /// SIGINT, then wait(timeout_s).
  int stop(double timeout_s);
  [[nodiscard]] bool running();
  /// Sends `sig` (e.g. SIGSTOP, SIGCONT) to the process.
  void signal(int sig) const;
  [[nodiscard]] std::string output() const;

 private:
  pid_t pid_ = -1;
  int status_ = -1;
  bool exited_ = false;
  std::string output_file_;
};

/// A UDP port for one test: base + test index, so parallel tests never share one.
[[nodiscard]] std::string lcm_url_for_port(int port);

/// Reads a whole file ("" if missing).
[[nodiscard]] std::string read_file(const std::string& path);
/// Value of a numeric JSON field (flat objects only); NaN if absent.
[[nodiscard]] double json_number(const std::string& json, const std::string& key);

}  // namespace lucid::testing
