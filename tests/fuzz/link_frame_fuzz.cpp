// SPDX-License-Identifier: MIT
// libFuzzer target for the board link's decoder: any byte stream, fed one byte at a time, never
// crashes, reads out of bounds or hangs (ASan, UBSan); a frame it accepts decodes as a payload
// exactly when its type and size are that payload's, and re-encodes to a frame that decodes to
// the same bytes.
// Built and run by scripts/fuzz (clang's -fsanitize=fuzzer); replayed by fuzz.replay.link_frame.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "lucid/link/frames.hpp"

namespace {

using namespace lucid::link;

template <class P>
void check_round_trip(const FrameDecoder& d) {
  P p{};
  const bool ours = d.header().type == static_cast<uint8_t>(P::kType) && d.payload_size() == wire_size<P>();
  if (decode_payload(d, p) != ours) std::abort();  // a frame of P's type and size always decodes as P
  if (!ours) return;
  uint8_t out[kMaxWireSize];
  const std::size_t n = encode_frame(p, d.header().seq, out, sizeof out);
  if (n == 0) std::abort();
  FrameDecoder again;
  int frames = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (again.push(out[i]) == DecodeStatus::kFrame) ++frames;
  }
  if (frames != 1 || again.payload_size() != d.payload_size() ||
      std::memcmp(again.payload(), d.payload(), d.payload_size()) != 0) {
    std::abort();  // the codec is not its own inverse
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  FrameDecoder d;
  for (std::size_t i = 0; i < size; ++i) {
    if (d.push(data[i]) != DecodeStatus::kFrame) continue;
    if (d.payload_size() > kMaxPayload) std::abort();
    check_round_trip<TelemetryPayload>(d);
    check_round_trip<StatusPayload>(d);
    check_round_trip<AckPayload>(d);
    check_round_trip<HeartbeatPayload>(d);
    check_round_trip<RequestPayload>(d);
    check_round_trip<ConfigPayload>(d);
    check_round_trip<HostCommandPayload>(d);
    check_round_trip<PilSensorPayload>(d);
  }
  if (d.counters().bytes != size) std::abort();
  return 0;
}
