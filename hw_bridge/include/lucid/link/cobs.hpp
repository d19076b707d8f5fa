// SPDX-License-Identifier: MIT
#pragma once
// Consistent Overhead Byte Stuffing (Cheshire and Baker, 1999): a frame without zero bytes, so
// a single 0x00 delimits frames on the wire and a receiver resynchronises at the next zero after
// any garbage. Overhead: one byte per 254 plus one. Portable: caller buffers, no heap, no
// exceptions; every error is a status.

#include <cstddef>
#include <cstdint>

namespace lucid::link {

/// Bytes COBS needs for `size` input bytes (without the delimiter).
constexpr std::size_t cobs_max_encoded_size(std::size_t size) { return size + size / 254U + 1U; }

/// Encodes `size` bytes into `out` (capacity `capacity`; no delimiter written). Returns the
/// encoded size, or 0 when `out` is too small.
inline std::size_t cobs_encode(const uint8_t* in, std::size_t size, uint8_t* out, std::size_t capacity) {
  if (capacity < cobs_max_encoded_size(size)) return 0;
  constexpr std::size_t kFullBlock = 254;  // non-zero bytes a block holds at most (code 0xFF)
  std::size_t o = 0;
  std::size_t i = 0;
  for (;;) {
    // A block: its code byte, then up to 254 non-zero bytes, ended by a zero (not written: the
    // code says where it was), by being full, or by the input's end.
    const std::size_t limit = size - i < kFullBlock ? size - i : kFullBlock;
    uint8_t* block = out + o + 1;
    std::size_t run = 0;
    for (; run < limit; ++run) {
      const uint8_t byte = in[i + run];
      if (byte == 0U) break;
      block[run] = byte;
    }
    out[o] = static_cast<uint8_t>(run + 1U);
    o += run + 1U;
    i += run;
    if (run == kFullBlock) continue;  // full: the next block starts here (at the end: an empty one)
    if (i == size) return o;
    ++i;  // the zero that ended the block
  }
}

enum class CobsStatus : uint8_t {
  kOk,
  kZeroInside,  ///< a 0x00 inside an encoded frame (the delimiter belongs outside)
  kOverrun,     ///< a code byte points past the end of the frame
  kTooSmall,    ///< the output buffer cannot hold the decoded bytes
  kEmpty,       ///< no bytes between two delimiters
};

/// Decodes `size` encoded bytes (without the delimiter) into `out`; `decoded` receives the size.
inline CobsStatus cobs_decode(const uint8_t* in, std::size_t size, uint8_t* out, std::size_t capacity,
                              std::size_t& decoded) {
  decoded = 0;
  if (size == 0) return CobsStatus::kEmpty;
  std::size_t i = 0;
  std::size_t o = 0;
  while (i < size) {
    const uint8_t code = in[i++];
    if (code == 0U) return CobsStatus::kZeroInside;
    const std::size_t run = code - 1U;
    if (i + run > size) return CobsStatus::kOverrun;
    if (o + run > capacity) return CobsStatus::kTooSmall;
    for (std::size_t k = 0; k < run; ++k) {
      if (in[i] == 0U) return CobsStatus::kZeroInside;
      out[o++] = in[i++];
    }
    if (code != 0xFFU && i < size) {  // the block ended in a zero (not the last block, not a full one)
      if (o >= capacity) return CobsStatus::kTooSmall;
      out[o++] = 0U;
    }
  }
  decoded = o;
  return CobsStatus::kOk;
}

}  // namespace lucid::link
