// SPDX-License-Identifier: MIT
#pragma once
// The refusal a request gets for its authentication verdict (docs/SAFETY.md, "Authenticated
// requests"): the same codes from lucid-controller's intake and from lucid-hw-bridge.

#include "lucid/common/request_auth.hpp"
#include "lucid/controller/supervisor.hpp"

namespace lucid::controller {

[[nodiscard]] constexpr Refusal refusal_of(AuthVerdict v) {
  if (v == AuthVerdict::kOk) return Refusal::kNone;
  if (is_unauthenticated(v)) return Refusal::kUnauthenticated;
  if (is_replayed(v)) return Refusal::kReplayed;
  return Refusal::kStale;
}

}  // namespace lucid::controller
