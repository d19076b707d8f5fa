// SPDX-License-Identifier: MIT
#pragma once
// Explicit little-endian packing of the link's fields (shifts, not memcpy of structs: no
// padding, no host byte order, no alignment assumptions). Floats are IEEE 754 binary32 on both
// ends (static_assert), sent as their bit pattern. On a little-endian machine (the Cortex-M4, x86,
// AArch64) a field's bytes are already in wire order and are copied as one unaligned access
// (memcpy of a fixed size: one LDR/STR on the M4, which the board does ~30 times per frame);
// elsewhere they are shifted byte by byte. Portable: no heap, no exceptions; a read past the
// buffer (received bytes: untrusted) sets ok() false and does nothing; the writer writes only
// into buffers sized from the fields it writes.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

namespace lucid::link {

static_assert(std::numeric_limits<float>::is_iec559 && sizeof(float) == 4, "the link sends IEEE 754 binary32");

namespace detail {
#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
constexpr bool kLittleEndian = true;  ///< a field's bytes in memory are its wire bytes
#else
constexpr bool kLittleEndian = false;
#endif
}  // namespace detail

/// Writes fields into a buffer they are known to fit, with no bounds check: a frame's own
/// buffer, sized by wire_size<P>() from the same visit() that writes it (frames.hpp). A check
/// per field would cost more than its store on the board (~30 single stores a frame).
class SizedWireWriter {
 public:
  explicit SizedWireWriter(uint8_t* data) : at_(data) {}
  void u8(uint8_t v) { put(v); }
  void u16(uint16_t v) { put(v); }
  void u32(uint32_t v) { put(v); }
  void u64(uint64_t v) { put(v); }
  void i32(int32_t v) { put(static_cast<uint32_t>(v)); }
  void f32(float v) {
    uint32_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    put(bits);
  }

 private:
  template <class U>
  void put(U v) {
    if constexpr (detail::kLittleEndian) {
      std::memcpy(at_, &v, sizeof v);
      at_ += sizeof v;
    } else {
      for (std::size_t i = 0; i < sizeof(U); ++i) *at_++ = static_cast<uint8_t>(v >> (8U * i));
    }
  }
  uint8_t* at_;
};

class WireReader {
 public:
  WireReader(const uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  uint8_t u8() { return get<uint8_t>(); }
  uint16_t u16() { return get<uint16_t>(); }
  uint32_t u32() { return get<uint32_t>(); }
  uint64_t u64() { return get<uint64_t>(); }
  int32_t i32() { return static_cast<int32_t>(get<uint32_t>()); }
  float f32() {
    const auto bits = get<uint32_t>();
    float v = 0.0F;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  /// Bytes not read yet.
  [[nodiscard]] std::size_t remaining() const { return size_ - pos_; }
  [[nodiscard]] bool ok() const { return ok_; }

 private:
  template <class U>
  U get() {
    if (!ok_ || size_ - pos_ < sizeof(U)) {
      ok_ = false;
      return 0;
    }
    U v = 0;
    if constexpr (detail::kLittleEndian) {
      std::memcpy(&v, data_ + pos_, sizeof v);
      pos_ += sizeof v;
    } else {
      for (std::size_t i = 0; i < sizeof(U); ++i) v = static_cast<U>(v | static_cast<U>(data_[pos_++]) << (8U * i));
    }
    return v;
  }
  const uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

/// A payload's binary32 field as the double the host computes in (exact).
[[nodiscard]] constexpr double widen(float v) { return static_cast<double>(v); }

}  // namespace lucid::link
