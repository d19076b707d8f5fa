// SPDX-License-Identifier: MIT
// lucid request tare [S]: one estimator_request_t to lucid-estimator, its answer, and the end
// of the tare it started.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <lucid/estimator_request_t.hpp>
#include <lucid/estimator_status_t.hpp>
#include <string>

#include "commands.hpp"
#include "lucid/common/bus.hpp"
#include "lucid/common/process.hpp"
#include "lucid/common/request_auth.hpp"
#include "lucid/config/config.hpp"

namespace lucid::tools {

namespace {

const char* tare_name(int8_t t) {
  static const char* const names[] = {"UNSUPPORTED", "NONE", "RUNNING", "DONE", "MOVED", "NO_REFERENCE", "IMPLAUSIBLE"};
  return t >= -1 && t <= 5 ? names[t + 1] : "?";
}

}  // namespace

/// `lucid request tare [S]`: a tare of lucid-estimator over S s (default 2) with robot and human
/// at rest; waits for the answer, then for the tare's end.
int run_tare_request(const CommonOptions& common, int64_t session, const std::string& value, double timeout_s,
                     const std::optional<AuthKey>& key) {
  estimator_request_t r{};
  r.session_id = session;
  r.request_id = wall_utime();
  r.kind = estimator_request_t::KIND_TARE;
  r.tare_s = 2.0;
  if (!value.empty()) {
    char* end = nullptr;
    r.tare_s = std::strtod(value.c_str(), &end);
    if (*end != '\0' || !std::isfinite(r.tare_s) || r.tare_s <= 0.0) {
      throw ConfigError("request tare: '" + value + "' is not a duration in s (allowed: 0.1 to 10)");
    }
  }
  LcmBus bus(common.lcm_url);
  const Channels channels{common.channel_prefix};
  bool answered = false, ended = false;
  estimator_status_t answer{};
  bus.subscribe<estimator_status_t>(channels.estimator_status(), [&](const estimator_status_t& st) {
    if (st.request_id != r.request_id || st.session_id != r.session_id) return;
    answer = st;
    answered = true;
    ended = !st.accepted || st.tare != estimator_status_t::TARE_RUNNING;
  });
  const int64_t deadline = monotonic_us() + static_cast<int64_t>((timeout_s + r.tare_s) * 1e6);
  int64_t next_send = 0;
  AuthCounter counter;
  while (!ended && monotonic_us() < deadline) {
    if (!answered && monotonic_us() >= next_send) {  // re-sent until answered: the same id gets the same answer
      r.utime = wall_utime();
      r.auth_counter = counter.next(r.utime);  // every send a new one, signed or not
      if (key) (void)sign_request(r, channels.estimator_request(), *key, r.auth_counter);
      bus.publish(channels.estimator_request(), r);
      next_send = monotonic_us() + 200000;
    }
    bus.handle_for(20000);
  }
  if (!answered) {
    std::fprintf(stderr, "lucid request tare: no answer on %s within %g s (is lucid-estimator running on %s?)\n",
                 channels.estimator_status().c_str(), timeout_s, common.lcm_url.c_str());
    return 3;
  }
  if (!ended) {
    std::fprintf(stderr, "lucid request tare: accepted, but no end of the tare within %g s (are samples arriving?)\n",
                 timeout_s + r.tare_s);
    return 3;
  }
  std::printf("tare (session %lld): %s%s; tare %s, correction %+.3f N, offset std %.2f N\n",
              static_cast<long long>(r.session_id), answer.accepted ? "" : "REFUSED: ", answer.reason.c_str(),
              tare_name(answer.tare), answer.tare_correction_n, answer.offset_std_n);
  return answer.accepted && answer.tare == estimator_status_t::TARE_DONE ? 0 : 1;
}

}  // namespace lucid::tools
