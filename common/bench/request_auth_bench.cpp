// SPDX-License-Identifier: MIT
// scripts/bench auth: what authenticating a request costs the receiver's thread (Google
// Benchmark). The baseline, measured in the same run, is what every receiver does with a
// request anyway: decode its bytes (LCM). Then the full check of a signed request
// (RequestAuthenticator: re-encode, HMAC-SHA-512-256, constant-time compare, freshness, order),
// the refusal of a forged one (the cost a stranger's flood imposes), and signing (the client).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <lucid/controller_request_t.hpp>
#include <string>
#include <vector>

#include "lucid/common/request_auth.hpp"

namespace {

constexpr int64_t kNowUs = 1'800'000'000'000'000;
const std::string kChannel = "CONTROLLER_REQUEST";

lucid::controller_request_t request() {
  lucid::controller_request_t r{};
  r.utime = kNowUs;
  r.session_id = 0x1234;
  r.request_id = 1;
  r.kind = lucid::controller_request_t::KIND_SET_FORCE_TARGET;
  r.f_des_n = 1.5;
  return r;
}

std::vector<uint8_t> encoded(const lucid::controller_request_t& r) {
  std::vector<uint8_t> bytes(static_cast<std::size_t>(r.getEncodedSize()));
  (void)r.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

void decode_request(benchmark::State& state) {  // the baseline
  const std::vector<uint8_t> bytes = encoded(request());
  lucid::controller_request_t r{};
  for (auto _ : state) {
    benchmark::DoNotOptimize(r.decode(bytes.data(), 0, static_cast<int>(bytes.size())));
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(decode_request);

void verify_signed(benchmark::State& state) {
  // The same signed request each time: after the first it is a replay, found by the same work
  // (re-encode, MAC, compare, freshness, the session's slot) up to the verdict.
  const lucid::AuthKey key = lucid::generate_key();
  lucid::RequestAuthenticator auth(key, true, 1'000'000, kNowUs - 1'000'000);
  lucid::controller_request_t r = request();
  (void)lucid::sign_request(r, kChannel, key, 1);
  for (auto _ : state) benchmark::DoNotOptimize(auth.check(kChannel, r, kNowUs));
  state.SetItemsProcessed(state.iterations());
  if (auth.accepted() != 1 || auth.replayed() + 1 != static_cast<int64_t>(state.iterations())) {
    state.SkipWithError("the signed request did not verify");
  }
}
BENCHMARK(verify_signed);

void refuse_forged(benchmark::State& state) {
  lucid::RequestAuthenticator auth(lucid::generate_key(), true, 1'000'000, kNowUs - 1'000'000);
  lucid::controller_request_t r = request();
  (void)lucid::sign_request(r, kChannel, lucid::generate_key(), 1);  // another key: a forgery
  for (auto _ : state) benchmark::DoNotOptimize(auth.check(kChannel, r, kNowUs));
  state.SetItemsProcessed(state.iterations());
  if (auth.unauthenticated() != static_cast<int64_t>(state.iterations())) state.SkipWithError("a forgery passed");
}
BENCHMARK(refuse_forged);

void sign(benchmark::State& state) {
  const lucid::AuthKey key = lucid::generate_key();
  lucid::controller_request_t r = request();
  int64_t counter = 0;
  for (auto _ : state) benchmark::DoNotOptimize(lucid::sign_request(r, kChannel, key, ++counter));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(sign);

}  // namespace

BENCHMARK_MAIN();
