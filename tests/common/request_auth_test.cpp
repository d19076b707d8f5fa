// SPDX-License-Identifier: MIT
// Authenticated requests: the MAC against libsodium's one-shot crypto_auth over the bytes the
// message type defines (an independent path), and every refusal RequestAuthenticator makes.
#include "lucid/common/request_auth.hpp"

#include <gtest/gtest.h>
#include <sodium.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <lucid/controller_request_t.hpp>
#include <lucid/estimator_request_t.hpp>
#include <string>
#include <vector>

#include "lucid/common/config_error.hpp"

namespace lucid {
namespace {

constexpr int64_t kNowUs = 1'800'000'000'000'000;  // a wall clock, us since the epoch
constexpr int64_t kAgeUs = 1'000'000;
const std::string kChannel = "CONTROLLER_REQUEST";

AuthKey key_of(uint8_t seed) {
  AuthKey k{};
  for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<uint8_t>(seed + 7 * i);
  return k;
}

controller_request_t arm(int64_t session, int64_t utime = kNowUs) {
  controller_request_t r{};
  r.utime = utime;
  r.session_id = session;
  r.request_id = 1;
  r.kind = controller_request_t::KIND_ARM;
  r.f_des_n = 1.5;
  return r;
}

RequestAuthenticator authenticator(const AuthKey& k) { return {k, true, kAgeUs, kNowUs - 10 * kAgeUs}; }

/// An ARM of `session` stamped `utime`, signed under `k` with `counter`: a's verdict at kNowUs.
AuthVerdict signed_check(RequestAuthenticator& a, const AuthKey& k, int64_t session, int64_t utime, int64_t counter) {
  controller_request_t r = arm(session, utime);
  (void)sign_request(r, kChannel, k, counter);
  return a.check(kChannel, r, kNowUs);
}

TEST(RequestAuth, TheMacIsCryptoAuthOverTheChannelAZeroByteAndTheEncodingWithTheMacZeroed) {
  const AuthKey k = key_of(3);
  controller_request_t r = arm(5);
  ASSERT_TRUE(sign_request(r, kChannel, k, 42));
  EXPECT_EQ(r.auth_counter, 42);
  // The reference: encode the message as LCM defines it (auth_mac zero), prepend the channel.
  controller_request_t zeroed = r;
  for (auto& b : zeroed.auth_mac) b = 0;
  std::vector<uint8_t> bytes(kChannel.begin(), kChannel.end());
  bytes.push_back(0);
  std::vector<uint8_t> encoding(static_cast<std::size_t>(zeroed.getEncodedSize()));
  ASSERT_EQ(zeroed.encode(encoding.data(), 0, static_cast<int>(encoding.size())), static_cast<int>(encoding.size()));
  bytes.insert(bytes.end(), encoding.begin(), encoding.end());
  unsigned char expected[crypto_auth_BYTES];
  ASSERT_EQ(sodium_init() >= 0, true);
  crypto_auth(expected, bytes.data(), bytes.size(), k.data());
  for (std::size_t i = 0; i < kAuthMacBytes; ++i) {
    EXPECT_EQ(static_cast<uint8_t>(r.auth_mac[i]), expected[i]) << i;
  }
  EXPECT_EQ(crypto_auth_verify(expected, bytes.data(), bytes.size(), k.data()), 0);
}

TEST(RequestAuth, ASignedRequestPassesAndEveryChangeOrAnotherKeyOrChannelFails) {
  const AuthKey k = key_of(1);
  controller_request_t r = arm(5);
  ASSERT_TRUE(sign_request(r, kChannel, k, 100));
  EXPECT_EQ(authenticator(k).check(kChannel, r, kNowUs), AuthVerdict::kOk);
  EXPECT_EQ(authenticator(key_of(2)).check(kChannel, r, kNowUs), AuthVerdict::kBadMac);
  EXPECT_EQ(authenticator(k).check("B2_CONTROLLER_REQUEST", r, kNowUs), AuthVerdict::kBadMac);
  const auto changed = [&](auto&& edit) {
    controller_request_t c = r;
    edit(c);
    return authenticator(k).check(kChannel, c, kNowUs);
  };
  EXPECT_EQ(changed([](controller_request_t& c) { c.kind = controller_request_t::KIND_RUN; }), AuthVerdict::kBadMac);
  EXPECT_EQ(changed([](controller_request_t& c) { c.session_id = 6; }), AuthVerdict::kBadMac);
  EXPECT_EQ(changed([](controller_request_t& c) { c.f_des_n = 1.5000001; }), AuthVerdict::kBadMac);
  EXPECT_EQ(changed([](controller_request_t& c) { c.auth_counter = 101; }), AuthVerdict::kBadMac);
  EXPECT_EQ(changed([](controller_request_t& c) { c.utime += 1; }), AuthVerdict::kBadMac);
  EXPECT_EQ(changed([](controller_request_t& c) { c.auth_mac[31] ^= 1; }), AuthVerdict::kBadMac);
  EXPECT_EQ(changed([](controller_request_t& c) {
              for (auto& b : c.auth_mac) b = 0;
            }),
            AuthVerdict::kUnsigned);
  // The other request type, signed the same way.
  estimator_request_t t{};
  t.utime = kNowUs;
  t.session_id = 5;
  t.kind = estimator_request_t::KIND_TARE;
  ASSERT_TRUE(sign_request(t, "ESTIMATOR_REQUEST", k, 7));
  EXPECT_EQ(authenticator(k).check("ESTIMATOR_REQUEST", t, kNowUs), AuthVerdict::kOk);
}

TEST(RequestAuth, WithoutAKeyEverythingIsRefusedUnlessAuthIsNotRequired) {
  controller_request_t r = arm(5);
  RequestAuthenticator strict(std::nullopt, true, kAgeUs, 0);
  EXPECT_EQ(strict.check(kChannel, r, kNowUs), AuthVerdict::kNoKey);
  ASSERT_TRUE(sign_request(r, kChannel, key_of(1), 1));
  EXPECT_EQ(strict.check(kChannel, r, kNowUs), AuthVerdict::kNoKey);
  EXPECT_EQ(strict.unauthenticated(), 2);
  // Not required: unsigned requests are taken, checked for freshness only (a counter anyone
  // could forge proves nothing): one session's requests at counter 0, one after the other.
  RequestAuthenticator open(std::nullopt, false, kAgeUs, 0);
  controller_request_t unsigned_arm = arm(5);
  EXPECT_EQ(open.check(kChannel, unsigned_arm, kNowUs), AuthVerdict::kOk);
  unsigned_arm.kind = controller_request_t::KIND_DISARM;
  EXPECT_EQ(open.check(kChannel, unsigned_arm, kNowUs), AuthVerdict::kOk);
  unsigned_arm.utime = kNowUs - 2 * kAgeUs;
  EXPECT_EQ(open.check(kChannel, unsigned_arm, kNowUs), AuthVerdict::kStale);
}

TEST(RequestAuth, ABackwardClockStepMovesTheStartWithItAndSessionZeroIsNeverRemembered) {
  const AuthKey k = key_of(5);
  RequestAuthenticator a(k, true, kAgeUs, kNowUs);  // started now
  EXPECT_EQ(signed_check(a, k, 5, kNowUs, 1), AuthVerdict::kOk);
  // NTP steps the clock back 20 s: requests stamped by the corrected clocks are still taken.
  const int64_t stepped = kNowUs - 20 * kAgeUs;
  controller_request_t r = arm(5, stepped);
  (void)sign_request(r, kChannel, k, 2);
  EXPECT_EQ(a.check(kChannel, r, stepped), AuthVerdict::kOk);
  // ... and one signed before the start, on the corrected clock, is still refused.
  controller_request_t before = arm(6, stepped - 1000);
  (void)sign_request(before, kChannel, k, 1);
  EXPECT_EQ(a.check(kChannel, before, stepped), AuthVerdict::kBeforeStart);
  // Session 0 (refused by every receiver) takes no place: a full table keeps all its sessions.
  RequestAuthenticator full = authenticator(k);
  constexpr auto kSessions = static_cast<int64_t>(RequestAuthenticator::kMaxSessions);
  for (int64_t s = 1; s <= kSessions; ++s) ASSERT_EQ(signed_check(full, k, s, kNowUs, 1), AuthVerdict::kOk);
  for (int64_t i = 0; i < 3; ++i) EXPECT_EQ(signed_check(full, k, 0, kNowUs, 1), AuthVerdict::kOk);
  EXPECT_EQ(full.evicted_fresh(), 0);
  for (int64_t s = 1; s <= kSessions; ++s) EXPECT_EQ(signed_check(full, k, s, kNowUs, 1), AuthVerdict::kReplayed);
}

TEST(RequestAuth, StaleFutureBeforeStartReplayedAndOutOfOrderAreRefusedAndCounted) {
  const AuthKey k = key_of(9);
  RequestAuthenticator a = authenticator(k);
  const auto send = [&](int64_t session, int64_t utime, int64_t counter) {
    return signed_check(a, k, session, utime, counter);
  };
  EXPECT_EQ(send(5, kNowUs - kAgeUs - 1, 1), AuthVerdict::kStale);
  EXPECT_EQ(send(5, kNowUs + kAgeUs + 1, 1), AuthVerdict::kStale);
  EXPECT_EQ(send(5, std::numeric_limits<int64_t>::min(), 1), AuthVerdict::kStale);  // no overflow
  EXPECT_EQ(send(5, std::numeric_limits<int64_t>::max(), 1), AuthVerdict::kStale);
  EXPECT_EQ(send(5, kNowUs - kAgeUs, 10), AuthVerdict::kOk);  // the window's edge is inside
  EXPECT_EQ(send(5, kNowUs, 10), AuthVerdict::kReplayed);
  EXPECT_EQ(send(5, kNowUs, 9), AuthVerdict::kOutOfOrder);
  EXPECT_EQ(send(5, kNowUs, 11), AuthVerdict::kOk);
  EXPECT_EQ(send(6, kNowUs, 3), AuthVerdict::kOk);  // another session has its own counter
  EXPECT_EQ(a.stale(), 4);
  EXPECT_EQ(a.replayed(), 2);
  EXPECT_EQ(a.accepted(), 3);
  EXPECT_EQ(a.unauthenticated(), 0);
  // A request signed before the receiver started: a recording, even within the age window.
  RequestAuthenticator restarted(k, true, kAgeUs, kNowUs - 1000);
  controller_request_t old = arm(5, kNowUs - 2000);
  (void)sign_request(old, kChannel, k, 50);
  EXPECT_EQ(restarted.check(kChannel, old, kNowUs), AuthVerdict::kBeforeStart);
  EXPECT_EQ(restarted.stale(), 1);
  // The texts name the field, the value and what is allowed.
  const std::string stale = a.explain(AuthVerdict::kStale, 5, kNowUs - 5 * kAgeUs, 1, kNowUs);
  EXPECT_NE(stale.find("utime 1799999995000000 us is -5.000 s from this clock (allowed: within 1 s)"),
            std::string::npos)
      << stale;
  const std::string order = a.explain(AuthVerdict::kOutOfOrder, 5, kNowUs, 9, kNowUs);
  EXPECT_NE(order.find("out of order: auth_counter 9 is not above 11, session 5's last"), std::string::npos) << order;
}

TEST(RequestAuth, TheSessionTableForgetsTheSessionHeardLongestAgoAndNeverRefusesForRoom) {
  const AuthKey k = key_of(4);
  RequestAuthenticator a = authenticator(k);
  const auto send = [&](int64_t session, int64_t utime, int64_t counter) {
    return signed_check(a, k, session, utime, counter);
  };
  constexpr auto kSessions = static_cast<int64_t>(RequestAuthenticator::kMaxSessions);
  for (int64_t s = 1; s <= kSessions; ++s) {
    ASSERT_EQ(send(s, kNowUs - 1000 + s, 1), AuthVerdict::kOk) << s;  // session 1 heard first
  }
  EXPECT_EQ(a.evicted_fresh(), 0);
  // One more session (an operator's disarm, say) is taken: session 1 is forgotten for it.
  EXPECT_EQ(send(1000, kNowUs, 1), AuthVerdict::kOk);
  EXPECT_EQ(a.evicted_fresh(), 1);
  EXPECT_EQ(send(2, kNowUs, 1), AuthVerdict::kReplayed);  // the others are still remembered
  EXPECT_EQ(send(kSessions, kNowUs, 1), AuthVerdict::kReplayed);
  EXPECT_EQ(send(1000, kNowUs, 1), AuthVerdict::kReplayed);
  // Session 1's counter is gone: its last request would be taken once more (counted above).
  EXPECT_EQ(send(1, kNowUs, 1), AuthVerdict::kOk);
  EXPECT_EQ(a.evicted_fresh(), 2);
}

std::string scratch_dir() {
  std::string pattern = ::testing::TempDir() + "/lucid-auth-XXXXXX";
  return mkdtemp(pattern.data()) != nullptr ? pattern : std::string();
}

mode_t mode_of(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? st.st_mode & 07777U : 0U;
}

std::string error_of(const std::string& path) {
  try {
    (void)read_key_file(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(RequestAuth, KeyFilesAreWrittenWithMode0600AndReadOnlyWhenNobodyElseCanRead) {
  const std::string dir = scratch_dir();
  ASSERT_FALSE(dir.empty());
  const std::string path = dir + "/key";
  const AuthKey k = generate_key();
  EXPECT_NE(k, generate_key());
  write_key_file(path, k, false);
  EXPECT_EQ(mode_of(path), 0600U);
  EXPECT_EQ(read_key_file(path), k);
  EXPECT_THROW(write_key_file(path, generate_key(), false), ConfigError);
  EXPECT_EQ(read_key_file(path), k);
  ASSERT_EQ(::chmod(path.c_str(), 0644), 0);
  EXPECT_NE(error_of(path).find("has mode 0644: allowed 0600 or stricter"), std::string::npos) << error_of(path);
  ASSERT_EQ(::chmod(path.c_str(), 0400), 0);
  EXPECT_EQ(read_key_file(path), k);
  ASSERT_EQ(::chmod(path.c_str(), 0644), 0);
  const AuthKey k2 = generate_key();
  write_key_file(path, k2, true);  // replaced: and made 0600 again
  EXPECT_EQ(mode_of(path), 0600U);
  EXPECT_EQ(read_key_file(path), k2);
  // Contents other than 64 hex digits.
  for (const char* text : {"", "abc\n", "zz00000000000000000000000000000000000000000000000000000000000000\n",
                           "00000000000000000000000000000000000000000000000000000000000000000\n"}) {
    const std::string bad = dir + "/bad";
    { std::ofstream(bad, std::ios::trunc) << text; }
    ASSERT_EQ(::chmod(bad.c_str(), 0600), 0);
    EXPECT_NE(error_of(bad).find("allowed content is 64 hex digits"), std::string::npos) << text;
  }
  EXPECT_NE(error_of(dir).find("not a regular file"), std::string::npos) << error_of(dir);
  const std::string fifo = dir + "/fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(error_of(fifo).find("not a regular file"), std::string::npos);  // and no hang in open
  // Another user's file would let that user choose the key (only root can make one here).
  const std::string foreign = dir + "/foreign";
  write_key_file(foreign, generate_key(), false);
  if (::chown(foreign.c_str(), 4242, 4242) == 0) {
    EXPECT_NE(error_of(foreign).find("is owned by uid 4242: allowed this process's user"), std::string::npos)
        << error_of(foreign);
  } else {
    std::printf("NOTE: not root, so no file of another owner can be made: the owner check went untested here\n");
  }
  // --force replaces the name, never the file a hard link shares, and leaves no temporary file.
  const std::string other = dir + "/other";
  ASSERT_EQ(::link(path.c_str(), other.c_str()), 0);
  const AuthKey k3 = generate_key();
  write_key_file(path, k3, true);
  EXPECT_EQ(read_key_file(other), k2);
  EXPECT_EQ(read_key_file(path), k3);
  int leftovers = 0;  // mkstemp's "key.XXXXXX" and "foreign.XXXXXX"
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().filename().string().find('.') != std::string::npos) ++leftovers;
  }
  EXPECT_EQ(leftovers, 0);
  EXPECT_NE(error_of(dir + "/none").find("make one with: lucid keygen"), std::string::npos);
  // The option first, then the environment.
  ASSERT_EQ(setenv(kKeyFileEnv, path.c_str(), 1), 0);
  EXPECT_EQ(key_source(""), path);
  EXPECT_EQ(load_key(""), std::optional<AuthKey>(k3));
  EXPECT_EQ(key_source("/elsewhere"), "/elsewhere");
  ASSERT_EQ(unsetenv(kKeyFileEnv), 0);
  EXPECT_EQ(load_key(""), std::nullopt);
  EXPECT_EQ(key_source(""), "");
}

TEST(RequestAuth, TheClientCounterGrowsEvenWhenTheClockDoesNot) {
  AuthCounter c;
  EXPECT_EQ(c.next(1000), 1000);
  EXPECT_EQ(c.next(1000), 1001);
  EXPECT_EQ(c.next(500), 1002);  // the clock stepped back
  EXPECT_EQ(c.next(5000), 5000);
}

}  // namespace
}  // namespace lucid
