// SPDX-License-Identifier: MIT
#pragma once
// A throwaway request key for one test process (docs/SAFETY.md, "Authenticated requests"):
// made once, written to a fresh temporary directory with mode 0600 and named by
// $LUCID_KEY_FILE, so every process a test starts (and `lucid request`) uses it. Tests sign
// the requests they publish themselves with signed().

#include <stdlib.h>
#include <unistd.h>

#include <cstdio>
#include <stdexcept>
#include <string>

#include "lucid/common/bus.hpp"
#include "lucid/common/request_auth.hpp"

namespace lucid::testing {

struct ThrowawayKey {
  AuthKey key{};
  std::string dir;
  std::string path;
};

/// The test process's key; the first call creates it and sets $LUCID_KEY_FILE.
inline const ThrowawayKey& throwaway_key() {
  static const ThrowawayKey k = [] {
    ThrowawayKey t;
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/lucid-key-XXXXXX";
    if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp " + pattern + " failed");
    t.dir = pattern;
    t.path = t.dir + "/request.key";
    t.key = generate_key();
    write_key_file(t.path, t.key, false);
    setenv(kKeyFileEnv, t.path.c_str(), 1);
    return t;
  }();
  return k;
}

/// The key file's path (creating the key): for processes started with --key-file.
inline const std::string& throwaway_key_path() { return throwaway_key().path; }

/// `m` signed for `channel` under `key` (default: the throwaway key), with a counter that grows
/// across every call in this process.
template <class Msg>
Msg signed_request(Msg m, const std::string& channel, const AuthKey& key) {
  static AuthCounter counter;
  (void)sign_request(m, channel, key, counter.next(wall_utime()));
  return m;
}
template <class Msg>
Msg signed_request(Msg m, const std::string& channel) {
  return signed_request(m, channel, throwaway_key().key);
}

}  // namespace lucid::testing
