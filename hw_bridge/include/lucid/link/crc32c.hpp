// SPDX-License-Identifier: MIT
#pragma once
// CRC-32C (Castagnoli: reflected polynomial 0x82F63B78, init and final xor 0xFFFFFFFF; check
// value of "123456789" 0xE3069283). Chosen over CRC-16/CCITT because the board link must catch
// every burst of up to 32 bits (any 32-bit CRC does; a 16-bit one only up to 16), and over the
// IEEE CRC-32 because Castagnoli's polynomial keeps Hamming distance 6 up to 5243 data bits
// (655 bytes, longer than any lucid frame): every 1- to 5-bit error in a decoded frame is
// caught. (On the wire a damaged COBS code byte moves bytes about, so there the guarantee is the
// CRC's 2^-32 plus the length and framing checks; tests/hw_bridge/link checks both.) The
// STM32F4's CRC unit computes only the IEEE polynomial, so both sides use this 1 KiB table
// (about 10 instructions per byte). Portable: no heap, no exceptions, constexpr table.

#include <array>
#include <cstddef>
#include <cstdint>

namespace lucid::link {

namespace detail {
constexpr uint32_t kCrc32cPolynomial = 0x82F63B78U;  ///< 0x1EDC6F41 bit-reversed
constexpr std::array<uint32_t, 256> crc32c_table() {
  std::array<uint32_t, 256> t{};
  for (uint32_t i = 0; i < 256U; ++i) {
    uint32_t c = i;
    for (int bit = 0; bit < 8; ++bit) c = (c & 1U) != 0U ? (c >> 1U) ^ kCrc32cPolynomial : c >> 1U;
    t[i] = c;
  }
  return t;
}
inline constexpr std::array<uint32_t, 256> kCrc32cTable = crc32c_table();
}  // namespace detail

/// Continues a CRC over `size` more bytes (start with crc32c_init(), end with crc32c_final()).
constexpr uint32_t crc32c_update(uint32_t state, const uint8_t* data, std::size_t size) {
  for (std::size_t i = 0; i < size; ++i) state = detail::kCrc32cTable[(state ^ data[i]) & 0xFFU] ^ (state >> 8U);
  return state;
}
constexpr uint32_t crc32c_init() { return 0xFFFFFFFFU; }
constexpr uint32_t crc32c_final(uint32_t state) { return state ^ 0xFFFFFFFFU; }

/// The CRC-32C of `size` bytes.
constexpr uint32_t crc32c(const uint8_t* data, std::size_t size) {
  return crc32c_final(crc32c_update(crc32c_init(), data, size));
}

}  // namespace lucid::link
