// SPDX-License-Identifier: MIT
// lucid request: one controller_request_t to lucid-controller, and its answer.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/controller_request_t.hpp>
#include <lucid/controller_status_t.hpp>
#include <memory>
#include <string>

#include "commands.hpp"
#include "lucid/common/bus.hpp"
#include "lucid/common/process.hpp"
#include "lucid/common/request_auth.hpp"
#include "lucid/config/config.hpp"

namespace lucid::tools {

namespace {

struct RequestOptions {
  CommonOptions common;
  SystemConfig config;
  std::unique_ptr<CliConfig> cli;
  std::string action;
  std::string value;
  int64_t session = 0;
  double timeout_s = 2.0;
  std::string key_file;
};

int8_t mode_code(const std::string& name) {
  if (name == "ff") return actuator_cmd_t::MODE_FF;
  if (name == "ff_acc") return actuator_cmd_t::MODE_FF_ACC;
  if (name == "full") return actuator_cmd_t::MODE_FULL;
  throw ConfigError("request run: mode '" + name + "' is not allowed, one of: ff, ff_acc, full");
}

const char* mode_name(int8_t m) {
  static const char* const names[] = {"DISABLED", "ARMED", "FF", "FF_ACC", "FULL", "FAULT"};
  return m >= 0 && m <= 5 ? names[m] : "?";
}

int run_request(RequestOptions& o) {
  o.cli->resolve();
  const int64_t session = o.session != 0 ? o.session : default_session();
  const std::optional<AuthKey> key = load_key(o.key_file);  // ConfigError: a missing or readable-by-others file
  if (!key) {
    std::fprintf(stderr,
                 "lucid request: no key (--key-file, $%s): the request goes unsigned and a receiver with "
                 "controller.require_auth refuses it\n",
                 kKeyFileEnv);
  }
  if (o.action == "tare") return run_tare_request(o.common, session, o.value, o.timeout_s, key);
  controller_request_t r{};
  r.session_id = session;
  r.request_id = wall_utime();  // unique enough per session; echoed back
  const auto& g = o.config.controller;
  r.robot_mass_kg = o.config.robot.mass_kg;
  r.kp_acc_kg = g.kp_acc_kg;
  r.ki_acc_n_s_per_m = g.ki_acc_n_s_per_m;
  r.kp_force = g.kp_force;
  r.kd_force_s = g.kd_force_s;
  const std::string& a = o.action;
  if (a == "arm") {
    r.kind = controller_request_t::KIND_ARM;
  } else if (a == "run") {
    r.kind = controller_request_t::KIND_RUN;
    r.mode = mode_code(o.value.empty() ? std::string("full") : o.value);
  } else if (a == "disarm") {
    r.kind = controller_request_t::KIND_DISARM;
  } else if (a == "reset") {
    r.kind = controller_request_t::KIND_RESET_FAULT;
  } else if (a == "gains") {
    r.kind = controller_request_t::KIND_SET_GAINS;
  } else if (a == "force") {
    r.kind = controller_request_t::KIND_SET_FORCE_TARGET;
    char* end = nullptr;
    r.f_des_n = std::strtod(o.value.c_str(), &end);
    if (o.value.empty() || *end != '\0' || !std::isfinite(r.f_des_n)) {
      throw ConfigError("request force: '" + o.value + "' is not a force in N");
    }
  } else {
    throw ConfigError("request: '" + a +
                      "' is not one of: arm, run [ff|ff_acc|full], disarm, reset, gains, force N, tare [S]");
  }
  if (!o.value.empty() && a != "run" && a != "force") {
    throw ConfigError("request " + a + ": takes no value, got '" + o.value + "'");
  }
  LcmBus bus(o.common.lcm_url);
  const Channels channels{o.common.channel_prefix};
  bool answered = false;
  controller_status_t answer{};
  bus.subscribe<controller_status_t>(channels.controller_status(), [&](const controller_status_t& st) {
    if (st.request_id == r.request_id && st.request_session == r.session_id) {
      answer = st;
      answered = true;
    }
  });
  const int64_t deadline = monotonic_us() + static_cast<int64_t>(o.timeout_s * 1e6);
  int64_t next_send = 0;
  AuthCounter counter;
  while (!answered && monotonic_us() < deadline) {
    if (monotonic_us() >= next_send) {  // re-sent until answered: requests are idempotent per id
      r.utime = wall_utime();
      r.auth_counter = counter.next(r.utime);  // every send a new one, signed or not
      if (key) (void)sign_request(r, channels.controller_request(), *key, r.auth_counter);
      bus.publish(channels.controller_request(), r);
      next_send = monotonic_us() + 200000;
    }
    bus.handle_for(20000);
  }
  if (!answered) {
    std::fprintf(stderr, "lucid request %s: no answer on %s within %g s (is lucid-controller running on %s?)\n",
                 a.c_str(), channels.controller_status().c_str(), o.timeout_s, o.common.lcm_url.c_str());
    return 3;
  }
  std::printf("%s (session %lld): %s%s; controller %s%s, faults %d\n", a.c_str(), static_cast<long long>(r.session_id),
              answer.accepted ? "accepted" : "REFUSED: ", answer.accepted ? "" : answer.refusal_text.c_str(),
              mode_name(answer.mode), answer.degraded ? " (degraded)" : "", answer.faults);
  return answer.accepted ? 0 : 1;
}

}  // namespace

Subcommand add_request_command(CLI::App& parent) {
  auto o = std::make_shared<RequestOptions>();
  auto* app = parent.add_subcommand(
      "request",
      "send a request to lucid-controller and print its answer (exit 0 accepted, 1 refused, 3 no answer):\n"
      "  arm | run [ff|ff_acc|full] | disarm | reset | gains (from --config/--controller.*) | force N\n"
      "or to lucid-estimator: tare [S] (default 2 s; robot and human at rest; exit 0 when it is done)");
  add_common_options(*app, o->common);
  o->cli = std::make_unique<CliConfig>(*app, o->config, std::vector<std::string>{"robot", "controller"});
  app->add_option("action", o->action, "arm, run, disarm, reset, gains, force or tare")->required();
  app->add_option("value", o->value, "run: the mode (default full); force: f_des in N; tare: seconds (default 2)");
  add_key_file_option(*app, o->key_file);
  app->add_option("--session", o->session, "session id (default: $LUCID_SESSION, else a hash of user@host)");
  app->add_option("--timeout", o->timeout_s, "wait this long for the answer [s]")
      ->check(CLI::Range(0.01, 600.0))
      ->capture_default_str();
  return {app, [o] { return run_request(*o); }};
}

}  // namespace lucid::tools
