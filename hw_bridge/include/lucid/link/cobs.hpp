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
  const uint8_t* src = in;
  const uint8_t* const end = in + size;
  uint8_t* code = out;     // the current block's code byte
  uint8_t* dst = out + 1;  // its next data byte
  for (;;) {
    // A block: its code byte, then up to 254 non-zero bytes, ended by a zero (not written: the
    // code says where it was), by being full, or by the input's end. Pointers, not indices: five
    // instructions a byte on the Cortex-M4 (the board encodes ~100 bytes a tick).
    const uint8_t* const block_end = static_cast<std::size_t>(end - src) < kFullBlock ? end : src + kFullBlock;
    const uint8_t* const start = src;
    while (src != block_end && *src != 0U) *dst++ = *src++;
    const auto run = static_cast<std::size_t>(src - start);
    *code = static_cast<uint8_t>(run + 1U);
    if (run != kFullBlock) {  // full: the next block starts here (at the end: an empty one)
      if (src == end) return static_cast<std::size_t>(dst - out);
      ++src;  // the zero that ended the block
    }
    code = dst++;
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
