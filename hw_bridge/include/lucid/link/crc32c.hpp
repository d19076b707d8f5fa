// SPDX-License-Identifier: MIT
#pragma once
// CRC-32C (Castagnoli: reflected polynomial 0x82F63B78, init and final xor 0xFFFFFFFF; check
// value of "123456789" 0xE3069283). Chosen over CRC-16/CCITT because the board link must catch
// every burst of up to 32 bits (any 32-bit CRC does; a 16-bit one only up to 16), and over the
// IEEE CRC-32 because Castagnoli's polynomial keeps Hamming distance 6 up to 5243 data bits
// (655 bytes, longer than any lucid frame): every 1- to 5-bit error in a decoded frame is
// caught. (On the wire a damaged COBS code byte moves bytes about, so there the guarantee is the
// CRC's 2^-32 plus the length and framing checks; tests/hw_bridge/link checks both.) The
// STM32F4's CRC unit computes only the IEEE polynomial, so both sides compute it in software,
// four bytes at a time with four 1 KiB tables (slicing-by-4, Kounavis and Berry 2005): about 3.6
// Cortex-M4 instructions per byte against 7 for the byte-wise table (the board checks a CRC
// over every frame it receives and sends, ~150 bytes per 5 kHz tick). Portable (a little-endian
// machine loads the word in one unaligned access, another assembles it from bytes): no heap, no
// exceptions, constexpr tables.

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "lucid/link/wire.hpp"

namespace lucid::link {

namespace detail {
constexpr uint32_t kCrc32cPolynomial = 0x82F63B78U;  ///< 0x1EDC6F41 bit-reversed
using Crc32cTables = std::array<std::array<uint32_t, 256>, 4>;
/// [0]: the byte-wise table (the CRC register after one byte i); [k]: after byte i and k zero
/// bytes, [k][i] = ([k-1][i] >> 8) ^ [0][[k-1][i] & 0xFF].
constexpr Crc32cTables crc32c_tables() {
  Crc32cTables t{};
  for (uint32_t i = 0; i < 256U; ++i) {
    uint32_t c = i;
    for (int bit = 0; bit < 8; ++bit) c = (c & 1U) != 0U ? (c >> 1U) ^ kCrc32cPolynomial : c >> 1U;
    t[0][i] = c;
  }
  for (std::size_t k = 1; k < t.size(); ++k) {
    for (std::size_t i = 0; i < 256U; ++i) t[k][i] = (t[k - 1][i] >> 8U) ^ t[0][t[k - 1][i] & 0xFFU];
  }
  return t;
}
inline constexpr Crc32cTables kCrc32cTables = crc32c_tables();
}  // namespace detail

/// Continues a CRC over `size` more bytes (start with crc32c_init(), end with crc32c_final()).
inline uint32_t crc32c_update(uint32_t state, const uint8_t* data, std::size_t size) {
  const detail::Crc32cTables& t = detail::kCrc32cTables;
  std::size_t i = 0;
  for (; i + 4U <= size; i += 4U) {
    uint32_t word = 0;  // the next four bytes, the first in the low byte
    if constexpr (detail::kLittleEndian) {
      std::memcpy(&word, data + i, sizeof word);
    } else {
      word = static_cast<uint32_t>(data[i]) | static_cast<uint32_t>(data[i + 1]) << 8U |
             static_cast<uint32_t>(data[i + 2]) << 16U | static_cast<uint32_t>(data[i + 3]) << 24U;
    }
    state ^= word;
    state = t[3][state & 0xFFU] ^ t[2][(state >> 8U) & 0xFFU] ^ t[1][(state >> 16U) & 0xFFU] ^ t[0][state >> 24U];
  }
  for (; i < size; ++i) state = t[0][(state ^ data[i]) & 0xFFU] ^ (state >> 8U);
  return state;
}
constexpr uint32_t crc32c_init() { return 0xFFFFFFFFU; }
constexpr uint32_t crc32c_final(uint32_t state) { return state ^ 0xFFFFFFFFU; }

/// The CRC-32C of `size` bytes.
inline uint32_t crc32c(const uint8_t* data, std::size_t size) {
  return crc32c_final(crc32c_update(crc32c_init(), data, size));
}

}  // namespace lucid::link
