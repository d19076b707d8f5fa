// SPDX-License-Identifier: MIT
#pragma once
// Explicit little-endian packing of the link's fields (shifts, not memcpy of structs: no
// padding, no host byte order, no alignment assumptions). Floats are IEEE 754 binary32 on both
// ends (static_assert), sent as their bit pattern. Portable: no heap, no exceptions; a write or
// read past the buffer sets ok() false and does nothing.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

namespace lucid::link {

static_assert(std::numeric_limits<float>::is_iec559 && sizeof(float) == 4, "the link sends IEEE 754 binary32");

class WireWriter {
 public:
  WireWriter(uint8_t* data, std::size_t capacity) : data_(data), capacity_(capacity) {}
  void u8(uint8_t v) { put(v, 1); }
  void u16(uint16_t v) { put(v, 2); }
  void u32(uint32_t v) { put(v, 4); }
  void u64(uint64_t v) { put(v, 8); }
  void i32(int32_t v) { put(static_cast<uint32_t>(v), 4); }
  void f32(float v) {
    uint32_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    put(bits, 4);
  }
  [[nodiscard]] std::size_t size() const { return size_; }
  [[nodiscard]] bool ok() const { return ok_; }

 private:
  void put(uint64_t v, std::size_t bytes) {
    if (!ok_ || capacity_ - size_ < bytes) {
      ok_ = false;
      return;
    }
    for (std::size_t i = 0; i < bytes; ++i) data_[size_++] = static_cast<uint8_t>(v >> (8U * i));
  }
  uint8_t* data_;
  std::size_t capacity_;
  std::size_t size_ = 0;
  bool ok_ = true;
};

class WireReader {
 public:
  WireReader(const uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  uint8_t u8() { return static_cast<uint8_t>(get(1)); }
  uint16_t u16() { return static_cast<uint16_t>(get(2)); }
  uint32_t u32() { return static_cast<uint32_t>(get(4)); }
  uint64_t u64() { return get(8); }
  int32_t i32() { return static_cast<int32_t>(static_cast<uint32_t>(get(4))); }
  float f32() {
    const auto bits = static_cast<uint32_t>(get(4));
    float v = 0.0F;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  /// Bytes not read yet.
  [[nodiscard]] std::size_t remaining() const { return size_ - pos_; }
  [[nodiscard]] bool ok() const { return ok_; }

 private:
  uint64_t get(std::size_t bytes) {
    if (!ok_ || size_ - pos_ < bytes) {
      ok_ = false;
      return 0;
    }
    uint64_t v = 0;
    for (std::size_t i = 0; i < bytes; ++i) v |= static_cast<uint64_t>(data_[pos_++]) << (8U * i);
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
