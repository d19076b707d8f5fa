// SPDX-License-Identifier: MIT
#pragma once
// A single-producer single-consumer byte ring between an interrupt and the loop: the USART's
// receive interrupt fills one that the 5 kHz tick drains, the tick fills one that the transmit
// interrupt drains. Either side may preempt the other: each index is written by one side only,
// with release/acquire ordering (lock-free 32-bit atomics on the Cortex-M4 and on the host).
// A full ring refuses the byte and counts it: nothing waits. Portable: no heap, no exceptions.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace lucid::board {

template <std::size_t Capacity>
class ByteRing {
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0, "the capacity is a power of two");
  static_assert(std::atomic<uint32_t>::is_always_lock_free, "an interrupt cannot wait for a lock");

 public:
  static constexpr std::size_t kCapacity = Capacity;

  /// Producer: false (and counted) when the ring is full.
  bool push(uint8_t byte) {
    const uint32_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) >= Capacity) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    data_[head & kMask] = byte;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Producer: as many of `n` bytes as fit, in order; the bytes taken.
  std::size_t push(const uint8_t* bytes, std::size_t n) {
    const uint32_t head = head_.load(std::memory_order_relaxed);
    const std::size_t room = Capacity - static_cast<std::size_t>(head - tail_.load(std::memory_order_acquire));
    const std::size_t take = n < room ? n : room;
    if (take == 0) return 0;
    const std::size_t offset = head & kMask;
    const std::size_t first = take < Capacity - offset ? take : Capacity - offset;  // up to the ring's end
    std::memcpy(data_ + offset, bytes, first);
    std::memcpy(data_, bytes + first, take - first);
    head_.store(head + static_cast<uint32_t>(take), std::memory_order_release);
    return take;
  }

  /// Consumer: false when the ring is empty.
  bool pop(uint8_t& byte) {
    const uint32_t tail = tail_.load(std::memory_order_relaxed);
    if (head_.load(std::memory_order_acquire) == tail) return false;
    byte = data_[tail & kMask];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  /// Consumer: the bytes readable in one piece (up to the ring's end), without taking them.
  [[nodiscard]] std::size_t peek(const uint8_t*& first) const {
    const uint32_t tail = tail_.load(std::memory_order_relaxed);
    const auto used = static_cast<std::size_t>(head_.load(std::memory_order_acquire) - tail);
    const std::size_t offset = tail & kMask;
    first = data_ + offset;
    return used < Capacity - offset ? used : Capacity - offset;
  }
  /// Consumer: the first `n` bytes peek() showed are done with.
  void consume(std::size_t n) {
    tail_.store(tail_.load(std::memory_order_relaxed) + static_cast<uint32_t>(n), std::memory_order_release);
  }

  [[nodiscard]] std::size_t size() const {
    return static_cast<std::size_t>(head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire));
  }
  [[nodiscard]] bool empty() const { return size() == 0; }
  /// Bytes refused because the ring was full.
  [[nodiscard]] uint32_t dropped() const { return dropped_.load(std::memory_order_relaxed); }

 private:
  static constexpr uint32_t kMask = static_cast<uint32_t>(Capacity - 1);
  uint8_t data_[Capacity]{};
  std::atomic<uint32_t> head_{0};  ///< written by the producer only
  std::atomic<uint32_t> tail_{0};  ///< written by the consumer only
  std::atomic<uint32_t> dropped_{0};
};

}  // namespace lucid::board
