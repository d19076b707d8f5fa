// SPDX-License-Identifier: MIT
#include "lucid/common/process.hpp"

#include <spdlog/cfg/env.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <climits>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>

#include "lucid/common/config_error.hpp"
#include "lucid/common/file_io.hpp"

namespace lucid {
namespace {
// Set by the handler on whichever thread takes the signal, read by the loop's: a lock-free atomic.
std::atomic<int> g_stop{0};
static_assert(std::atomic<int>::is_always_lock_free, "the stop signal's handler needs a lock-free atomic");

/// Thrown by parse_command_line once CLI11 has printed help or an error.
struct ExitRequest {
  int code;
};
extern "C" void on_stop_signal(int /*signal*/) { g_stop.fetch_add(1); }
}  // namespace

void add_common_options(CLI::App& app, CommonOptions& options) {
  app.add_option("--lcm-url", options.lcm_url, "LCM URL (udpm://GROUP:PORT?ttl=N, memq://, file://)")
      ->capture_default_str();
  app.add_option("--channel-prefix", options.channel_prefix, "prefix for every channel name");
  app.add_option("--log-level", options.log_level, "trace, debug, info, warn, error, critical, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
}

void setup_logging(const std::string& name, const std::string& level) {
  auto logger = spdlog::stderr_color_mt(name);
  logger->set_pattern("[%H:%M:%S.%e] [%n] [%^%l%$] %v");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(level));
  spdlog::cfg::load_env_levels();
}

void install_signal_handler(int signo, void (*handler)(int), bool restart) {
  struct sigaction action {};
  action.sa_handler = handler;
  sigemptyset(&action.sa_mask);
  action.sa_flags = restart ? SA_RESTART : 0;
  sigaction(signo, &action, nullptr);
}

void install_stop_signals() {
  // No SA_RESTART: blocking waits return with EINTR and see the flag.
  install_signal_handler(SIGINT, on_stop_signal, false);
  install_signal_handler(SIGTERM, on_stop_signal, false);
}

bool stop_requested() { return g_stop.load() != 0; }
int stop_signals() { return g_stop.load(); }
void request_stop() { g_stop.fetch_add(1); }

void parse_command_line(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);  // prints the help, or the error with a usage hint
    throw ExitRequest{code == 0 ? 0 : 2};
  }
}

int run_process(const std::string& name, const std::function<int()>& body) {
  try {
    return body();
  } catch (const ExitRequest& e) {
    return e.code;
  } catch (const CLI::ParseError& e) {
    // --help and --version are "errors" with exit code 0.
    return e.get_exit_code() == 0 ? 0 : (std::fprintf(stderr, "%s: %s\n", name.c_str(), e.what()), 2);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "%s: configuration error: %s\n", name.c_str(), e.what());
    return 2;
  } catch (const IoError& e) {
    std::fprintf(stderr, "%s: I/O error: %s\n", name.c_str(), e.what());
    return kIoErrorExitCode;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", name.c_str(), e.what());
    return 1;
  }
}

std::string executable_dir() {
  char buf[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return ".";
  buf[n] = '\0';
  return std::filesystem::path(buf).parent_path().string();
}

int run_child(const std::vector<std::string>& args) {
  if (args.empty()) return -1;
  std::vector<std::string> copy = args;  // execv wants char*, not const char*
  std::vector<char*> argv;
  argv.reserve(copy.size() + 1);
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::fflush(stdout);  // the child must not repeat buffered output
  std::fflush(stderr);
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  pid_t waited = -1;
  do {
    waited = ::waitpid(pid, &status, 0);
  } while (waited < 0 && errno == EINTR);
  if (waited != pid || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

namespace {
std::tm now_parts(bool utc) {
  const std::time_t now = std::time(nullptr);
  std::tm parts{};
  if (utc) {
    ::gmtime_r(&now, &parts);
  } else {
    ::localtime_r(&now, &parts);
  }
  return parts;
}
}  // namespace

std::string local_time_stamp() {
  const std::tm parts = now_parts(false);
  char text[32];
  return std::strftime(text, sizeof text, "%Y%m%d-%H%M%S", &parts) > 0 ? std::string(text) : std::string();
}

std::string utc_time_text() {
  const std::tm parts = now_parts(true);
  char text[32];
  return std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S", &parts) > 0 ? std::string(text) : std::string();
}

}  // namespace lucid
