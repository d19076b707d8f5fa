// SPDX-License-Identifier: MIT
#pragma once
// Authenticated requests (docs/SAFETY.md, "Authenticated requests"). A request that changes
// what the robot does (controller_request_t, estimator_request_t) carries auth_counter and
// auth_mac: HMAC-SHA-512-256 (libsodium's crypto_auth) under a key the operators' machines
// share, over the channel name, a zero byte and the message's LCM encoding with auth_mac
// zeroed. The channel is in the MAC, so a request for one bench cannot be replayed on
// another bench's prefix; the fingerprint in the encoding binds it to its type.
//
// RequestAuthenticator is what a receiver asks before it looks at a request: the MAC
// verifies; utime is within max_age of the receiver's clock and not before the receiver
// started (a request recorded earlier cannot be replayed into a restarted process); and
// auth_counter is above the last one of its session (equal: a replay; lower: out of order).
// No allocation, no exception, no lock: the receivers call it on their loop or intake thread.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

namespace CLI {
class App;
}

namespace lucid {

inline constexpr std::size_t kAuthKeyBytes = 32;  ///< crypto_auth_KEYBYTES
inline constexpr std::size_t kAuthMacBytes = 32;  ///< crypto_auth_BYTES
using AuthKey = std::array<uint8_t, kAuthKeyBytes>;

enum class AuthVerdict : uint8_t {
  kOk = 0,
  kNoKey,        ///< this receiver holds no key and controller.require_auth is true
  kUnsigned,     ///< auth_mac all zero while a key is held
  kBadMac,       ///< the MAC does not verify: another key, or a changed field
  kStale,        ///< utime beyond max_age from the receiver's clock
  kBeforeStart,  ///< utime before the receiver started (a recorded request)
  kReplayed,     ///< auth_counter equals the session's last
  kOutOfOrder,   ///< auth_counter below the session's last
  kTooLarge,     ///< the encoding exceeds the buffer (not a request type)
};

[[nodiscard]] constexpr bool is_unauthenticated(AuthVerdict v) {
  return v == AuthVerdict::kNoKey || v == AuthVerdict::kUnsigned || v == AuthVerdict::kBadMac ||
         v == AuthVerdict::kTooLarge;
}
[[nodiscard]] constexpr bool is_replayed(AuthVerdict v) {
  return v == AuthVerdict::kReplayed || v == AuthVerdict::kOutOfOrder;
}
[[nodiscard]] constexpr bool is_stale(AuthVerdict v) {
  return v == AuthVerdict::kStale || v == AuthVerdict::kBeforeStart;
}

namespace auth_detail {
inline constexpr std::size_t kMaxEncodedBytes = 512;
/// HMAC-SHA-512-256 of channel, '\0', data[0..n) (libsodium; sodium_init() first).
void mac(const AuthKey& key, const char* channel, const uint8_t* data, std::size_t n, uint8_t (&out)[kAuthMacBytes]);
/// Constant-time comparison (sodium_memcmp).
[[nodiscard]] bool equal(const uint8_t (&a)[kAuthMacBytes], const int8_t (&b)[kAuthMacBytes]);
/// Encodes `m` with auth_mac zeroed into buf; returns its size, or -1 when it does not fit.
template <class Msg>
int encode_unsigned(const Msg& m, std::array<uint8_t, kMaxEncodedBytes>& buf) {
  Msg copy = m;
  for (auto& b : copy.auth_mac) b = 0;
  const int n = copy.getEncodedSize();
  if (n <= 0 || static_cast<std::size_t>(n) > buf.size()) return -1;
  return copy.encode(buf.data(), 0, n) == n ? n : -1;
}
}  // namespace auth_detail

/// Sets m.auth_counter = counter and m.auth_mac for `channel` under `key`. Returns false when
/// the message does not fit the encoding buffer (never for the request types).
template <class Msg>
bool sign_request(Msg& m, const std::string& channel, const AuthKey& key, int64_t counter) {
  m.auth_counter = counter;
  std::array<uint8_t, auth_detail::kMaxEncodedBytes> buf{};
  const int n = auth_detail::encode_unsigned(m, buf);
  if (n < 0) return false;
  uint8_t tag[kAuthMacBytes];
  auth_detail::mac(key, channel.c_str(), buf.data(), static_cast<std::size_t>(n), tag);
  for (std::size_t i = 0; i < kAuthMacBytes; ++i) m.auth_mac[i] = static_cast<int8_t>(tag[i]);
  return true;
}

/// A client's counter: strictly increasing within the process and seeded from the wall clock,
/// so successive `lucid request` runs of one session keep growing while the clock does.
class AuthCounter {
 public:
  [[nodiscard]] int64_t next(int64_t wall_us) {
    last_ = wall_us > last_ ? wall_us : last_ + 1;
    return last_;
  }

 private:
  int64_t last_ = 0;
};

class RequestAuthenticator {
 public:
  /// Sessions remembered: when more ask within max_age, the one heard longest ago is forgotten.
  static constexpr std::size_t kMaxSessions = 64;

  /// `key`: none means every request is refused (kNoKey) when `required`, and when not, every
  /// request is taken unsigned, checked for freshness only. Session 0 is never remembered (the
  /// receivers refuse it themselves).
  /// `not_before_us`: the receiver's start on the wall clock.
  RequestAuthenticator(std::optional<AuthKey> key, bool required, int64_t max_age_us, int64_t not_before_us);

  /// The verdict on `m` (a request type) heard on `channel`; counts it. kOk also records its
  /// counter, so the same message a second time is kReplayed.
  template <class Msg>
  AuthVerdict check(const std::string& channel, const Msg& m, int64_t wall_now_us) {
    const AuthVerdict v = verify(channel, m, wall_now_us);
    count(v);
    return v;
  }

  /// "auth_counter 12 is not above 15, this session's last: out of order" and the like, naming
  /// the field, the value and what is allowed. Allocates: for refusals, off the hot path.
  [[nodiscard]] std::string explain(AuthVerdict v, int64_t session_id, int64_t utime, int64_t counter,
                                    int64_t wall_now_us) const;

  [[nodiscard]] bool has_key() const { return key_.has_value(); }
  [[nodiscard]] bool required() const { return required_; }
  [[nodiscard]] int64_t max_age_us() const { return max_age_us_; }
  [[nodiscard]] int64_t unauthenticated() const { return unauthenticated_; }
  [[nodiscard]] int64_t replayed() const { return replayed_; }
  [[nodiscard]] int64_t stale() const { return stale_; }
  [[nodiscard]] int64_t accepted() const { return accepted_; }
  /// Sessions forgotten within the age window to make room (more than kMaxSessions at once):
  /// each could have one request replayed.
  [[nodiscard]] int64_t evicted_fresh() const { return evicted_fresh_; }

 private:
  struct Seen {
    int64_t session_id = 0;  ///< 0: free
    int64_t counter = 0;
    int64_t utime = 0;
  };

  template <class Msg>
  AuthVerdict verify(const std::string& channel, const Msg& m, int64_t wall_now_us) {
    if (key_) {
      bool zero = true;
      for (const auto b : m.auth_mac) zero = zero && b == 0;
      if (zero) return AuthVerdict::kUnsigned;
      std::array<uint8_t, auth_detail::kMaxEncodedBytes> buf{};
      const int n = auth_detail::encode_unsigned(m, buf);
      if (n < 0) return AuthVerdict::kTooLarge;
      uint8_t tag[kAuthMacBytes];
      auth_detail::mac(*key_, channel.c_str(), buf.data(), static_cast<std::size_t>(n), tag);
      if (!auth_detail::equal(tag, m.auth_mac)) return AuthVerdict::kBadMac;
    } else if (required_) {
      return AuthVerdict::kNoKey;
    }
    // Unsigned (no key, not required): a counter proves nothing anyone could not forge, so only
    // freshness is checked.
    return fresh_and_in_order(m.session_id, m.utime, m.auth_counter, wall_now_us, key_.has_value());
  }
  AuthVerdict fresh_and_in_order(int64_t session_id, int64_t utime, int64_t counter, int64_t wall_now_us,
                                 bool check_order);
  void count(AuthVerdict v);
  [[nodiscard]] const Seen* find(int64_t session_id) const;

  std::optional<AuthKey> key_;
  bool required_;
  int64_t max_age_us_;
  int64_t not_before_us_;  ///< the start on the wall clock, moved back with every backward clock step
  int64_t last_wall_us_;   ///< the wall clock at the last check
  std::array<Seen, kMaxSessions> seen_{};
  int64_t unauthenticated_ = 0;
  int64_t replayed_ = 0;
  int64_t stale_ = 0;
  int64_t accepted_ = 0;
  int64_t evicted_fresh_ = 0;
};

// Key files (process setup: these throw lucid::ConfigError, naming the path and what is wrong).

/// The environment variable that names the key file when no option does.
inline constexpr const char* kKeyFileEnv = "LUCID_KEY_FILE";
/// A new random key (randombytes_buf).
[[nodiscard]] AuthKey generate_key();
/// Writes `key` as 64 hex digits and a newline to `path`, created with mode 0600; refuses an
/// existing file unless `overwrite`.
void write_key_file(const std::string& path, const AuthKey& key, bool overwrite);
/// Reads a key file: a regular file of mode 0600 or stricter (no group or other bits), 64 hex
/// digits and an optional newline.
[[nodiscard]] AuthKey read_key_file(const std::string& path);
/// The key named by `option` (when not empty), else by $LUCID_KEY_FILE (when set), else none.
[[nodiscard]] std::optional<AuthKey> load_key(const std::string& option);
/// Where load_key(option) reads from ("" when nowhere), for start-up lines.
[[nodiscard]] std::string key_source(const std::string& option);
/// Adds --key-file FILE to a process that takes requests or sends them.
void add_key_file_option(CLI::App& app, std::string& key_file);
/// Logs how this process authenticates requests: with the key from `source`, or (a warning)
/// refusing every request for want of one, or accepting unsigned ones (require_auth = false).
void log_auth_startup(const std::optional<AuthKey>& key, bool required, const std::string& source);

}  // namespace lucid
