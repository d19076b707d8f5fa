// SPDX-License-Identifier: MIT
#include "lucid/common/request_auth.hpp"

#include <fcntl.h>
#include <sodium.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "lucid/common/config_error.hpp"

namespace lucid {

static_assert(kAuthKeyBytes == crypto_auth_KEYBYTES && kAuthMacBytes == crypto_auth_BYTES,
              "the key and tag sizes are libsodium's crypto_auth (HMAC-SHA-512-256)");

namespace {

void init_sodium() {
  // Thread-safe once; afterwards a guard check. sodium_init() fails only without an entropy source.
  static const bool ok = sodium_init() >= 0;
  if (!ok) std::abort();  // not reachable on Linux with getrandom(); no key can be made or checked without it
}

std::string octal_mode(mode_t m) {
  char text[8];
  std::snprintf(text, sizeof text, "%04o", static_cast<unsigned>(m & 07777U));
  return text;
}

}  // namespace

namespace auth_detail {

void mac(const AuthKey& key, const char* channel, const uint8_t* data, std::size_t n, uint8_t (&out)[kAuthMacBytes]) {
  init_sodium();
  crypto_auth_hmacsha512256_state state;
  crypto_auth_hmacsha512256_init(&state, key.data(), key.size());
  const std::size_t channel_bytes = std::strlen(channel) + 1;  // with its terminating zero: channel | data
  crypto_auth_hmacsha512256_update(&state, reinterpret_cast<const unsigned char*>(channel), channel_bytes);
  crypto_auth_hmacsha512256_update(&state, data, n);
  crypto_auth_hmacsha512256_final(&state, out);
  sodium_memzero(&state, sizeof state);
}

bool equal(const uint8_t (&a)[kAuthMacBytes], const int8_t (&b)[kAuthMacBytes]) {
  return sodium_memcmp(a, b, kAuthMacBytes) == 0;
}

}  // namespace auth_detail

RequestAuthenticator::RequestAuthenticator(std::optional<AuthKey> key, bool required, int64_t max_age_us,
                                           int64_t not_before_us)
    : key_(key),
      required_(required),
      max_age_us_(max_age_us),
      not_before_us_(not_before_us),
      last_wall_us_(not_before_us) {
  init_sodium();
}

const RequestAuthenticator::Seen* RequestAuthenticator::find(int64_t session_id) const {
  for (const auto& s : seen_) {
    if (s.session_id == session_id && session_id != 0) return &s;
  }
  return nullptr;
}

AuthVerdict RequestAuthenticator::fresh_and_in_order(int64_t session_id, int64_t utime, int64_t counter,
                                                     int64_t wall_now_us, bool check_order) {
  // The wall clock stepped back (NTP correcting a clock that ran ahead): the start moves with
  // it, or every request, a disarm too, would be "before the start" until the clock caught up.
  if (wall_now_us < last_wall_us_) not_before_us_ -= last_wall_us_ - wall_now_us;
  last_wall_us_ = wall_now_us;
  // Written so that a huge |utime| cannot overflow: compare against bounds, never subtract.
  if (utime < wall_now_us - max_age_us_ || utime > wall_now_us + max_age_us_) return AuthVerdict::kStale;
  if (utime < not_before_us_) return AuthVerdict::kBeforeStart;
  if (!check_order || session_id == 0) return AuthVerdict::kOk;  // 0 would mark a slot free
  Seen* slot = nullptr;
  Seen* oldest = seen_.data();  // a free slot, else the session heard longest ago
  for (auto& s : seen_) {
    if (s.session_id == session_id) {
      slot = &s;
      break;
    }
    if (oldest->session_id != 0 && (s.session_id == 0 || s.utime < oldest->utime)) oldest = &s;
  }
  if (slot != nullptr) {
    if (counter == slot->counter) return AuthVerdict::kReplayed;
    if (counter < slot->counter) return AuthVerdict::kOutOfOrder;
  } else {
    // Only authenticated requests get here, so
    // only a key holder can fill the table; an operator's disarm is never refused for room.
    if (oldest->session_id != 0 && oldest->utime >= wall_now_us - max_age_us_) ++evicted_fresh_;
    slot = oldest;
    slot->session_id = session_id;
  }
  slot->counter = counter;
  slot->utime = utime;
  return AuthVerdict::kOk;
}

void RequestAuthenticator::count(AuthVerdict v) {
  if (v == AuthVerdict::kOk) {
    ++accepted_;
  } else if (is_unauthenticated(v)) {
    ++unauthenticated_;
  } else if (is_replayed(v)) {
    ++replayed_;
  } else if (is_stale(v)) {
    ++stale_;
  }
}

std::string RequestAuthenticator::explain(AuthVerdict v, int64_t session_id, int64_t utime, int64_t counter,
                                          int64_t wall_now_us) const {
  char text[200];
  const double age_s = static_cast<double>(max_age_us_) * 1e-6;
  switch (v) {
    case AuthVerdict::kOk:
      return "";
    case AuthVerdict::kNoKey:
      return "unauthenticated: this process holds no key (start it with --key-file or $LUCID_KEY_FILE; "
             "make one with lucid keygen)";
    case AuthVerdict::kUnsigned:
      return "unauthenticated: auth_mac is all zero (sign requests with the operators' key: lucid request "
             "--key-file or $LUCID_KEY_FILE)";
    case AuthVerdict::kBadMac:
      return "unauthenticated: auth_mac does not verify under this process's key (another key, another "
             "channel, or a changed field)";
    case AuthVerdict::kStale:
      std::snprintf(text, sizeof text, "stale: utime %lld us is %.3f s from this clock (allowed: within %.3g s)",
                    static_cast<long long>(utime),
                    (static_cast<double>(utime) - static_cast<double>(wall_now_us)) * 1e-6, age_s);
      return text;
    case AuthVerdict::kBeforeStart:
      std::snprintf(text, sizeof text,
                    "stale: utime %lld us is before this process started (%lld us): a recorded request",
                    static_cast<long long>(utime), static_cast<long long>(not_before_us_));
      return text;
    case AuthVerdict::kReplayed:
    case AuthVerdict::kOutOfOrder: {
      const Seen* s = find(session_id);
      std::snprintf(text, sizeof text, "%s: auth_counter %lld is not above %lld, session %lld's last",
                    v == AuthVerdict::kReplayed ? "replayed" : "out of order", static_cast<long long>(counter),
                    static_cast<long long>(s != nullptr ? s->counter : 0), static_cast<long long>(session_id));
      return text;
    }
    case AuthVerdict::kTooLarge:
      return "unauthenticated: the message is too large to be a request";
  }
  return "?";
}

AuthKey generate_key() {
  init_sodium();
  AuthKey key{};
  crypto_auth_keygen(key.data());
  return key;
}

void write_key_file(const std::string& path, const AuthKey& key, bool overwrite) {
  const auto fail = [&](const std::string& what, int e) {
    return ConfigError("key file '" + path + "': " + what + std::strerror(e));
  };
  // The key goes into a new file of mode 0600 beside the target (mkstemp), and only then takes
  // the target's name, in one step: no other mode, hard link or half-written file ever holds it,
  // and a failure leaves an existing key as it was.
  std::string tmp = path + ".XXXXXX";
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) throw fail("cannot create a file beside it: ", errno);
  char hex[2 * kAuthKeyBytes + 2];
  sodium_bin2hex(hex, sizeof hex - 1, key.data(), key.size());
  hex[2 * kAuthKeyBytes] = '\n';
  hex[2 * kAuthKeyBytes + 1] = '\0';
  int e = 0;
  if (::fchmod(fd, 0600) != 0) e = errno;
  std::size_t done = 0;
  while (e == 0 && done < 2 * kAuthKeyBytes + 1) {
    const ssize_t n = ::write(fd, hex + done, 2 * kAuthKeyBytes + 1 - done);
    if (n < 0 && errno != EINTR) e = errno;
    if (n > 0) done += static_cast<std::size_t>(n);
  }
  sodium_memzero(hex, sizeof hex);
  if (e == 0 && ::fsync(fd) != 0) e = errno;
  if (::close(fd) != 0 && e == 0) e = errno;
  if (e != 0) {
    ::unlink(tmp.c_str());
    throw fail("write failed: ", e);
  }
  // rename replaces the target (a symlink itself, not what it points to); link refuses one.
  if (overwrite ? ::rename(tmp.c_str(), path.c_str()) != 0 : ::link(tmp.c_str(), path.c_str()) != 0) e = errno;
  ::unlink(tmp.c_str());  // after link: the second name; after rename: already gone
  if (e == EEXIST) {
    throw ConfigError("key file '" + path + "': " + std::strerror(e) + " (it exists: give --force to replace it)");
  }
  if (e != 0) throw fail("", e);
}

AuthKey read_key_file(const std::string& path) {
  // Non-blocking: a FIFO in its place must not hang the open before fstat refuses it.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    const int e = errno;
    throw ConfigError("key file '" + path + "': " + std::strerror(e) + " (make one with: lucid keygen -o " + path +
                      ")");
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw ConfigError("key file '" + path + "': not a regular file");
  }
  // Another user's file (in a directory others can write) would let them choose the key.
  if (st.st_uid != ::geteuid() && st.st_uid != 0) {
    ::close(fd);
    throw ConfigError("key file '" + path + "' is owned by uid " + std::to_string(st.st_uid) +
                      ": allowed this process's user (uid " + std::to_string(::geteuid()) + ") or root");
  }
  if ((st.st_mode & 077U) != 0U) {
    ::close(fd);
    throw ConfigError("key file '" + path + "' has mode " + octal_mode(st.st_mode) +
                      ": allowed 0600 or stricter, readable by its owner only (chmod 600 '" + path + "')");
  }
  char buf[2 * kAuthKeyBytes + 3] = {};
  const ssize_t n = ::read(fd, buf, sizeof buf);
  ::close(fd);
  std::size_t len = n > 0 ? static_cast<std::size_t>(n) : 0U;
  if (len > 0 && buf[len - 1] == '\n') --len;
  AuthKey key{};
  std::size_t bin_len = 0;
  const char* end = nullptr;
  const bool ok = len == 2 * kAuthKeyBytes &&
                  sodium_hex2bin(key.data(), key.size(), buf, len, nullptr, &bin_len, &end) == 0 &&
                  bin_len == kAuthKeyBytes && end == buf + len;
  sodium_memzero(buf, sizeof buf);
  if (!ok) {
    throw ConfigError("key file '" + path + "': allowed content is " + std::to_string(2 * kAuthKeyBytes) +
                      " hex digits and a newline (as lucid keygen writes)");
  }
  return key;
}

std::string key_source(const std::string& option) {
  if (!option.empty()) return option;
  const char* env = std::getenv(kKeyFileEnv);
  return env != nullptr ? std::string(env) : std::string();
}

std::optional<AuthKey> load_key(const std::string& option) {
  const std::string path = key_source(option);
  if (path.empty()) return std::nullopt;
  return read_key_file(path);
}

void add_key_file_option(CLI::App& app, std::string& key_file) {
  app.add_option("--key-file", key_file,
                 "the operators' request key, mode 0600 (made by lucid keygen; default $LUCID_KEY_FILE)");
}

void log_auth_startup(const std::optional<AuthKey>& key, bool required, const std::string& source) {
  if (key) {
    spdlog::info("requests: authenticated with the key of {}", source);
  } else if (required) {
    spdlog::warn(
        "requests: no key (--key-file, $LUCID_KEY_FILE): every request will be refused as unauthenticated "
        "(controller.require_auth = true)");
  } else {
    spdlog::warn(
        "requests: UNSIGNED requests accepted (controller.require_auth = false, no key): anyone who can reach "
        "this network can arm the robot");
  }
}

}  // namespace lucid
