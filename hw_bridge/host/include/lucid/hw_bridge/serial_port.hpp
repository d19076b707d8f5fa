// SPDX-License-Identifier: MIT
#pragma once
// The bridge's end of the board link: a serial device (termios raw, 8N1, no flow control, the
// configured baud) or a pseudo-terminal (lucid-board-emu), opened non-blocking and exclusive.
// Reads and writes never block; a device that disappears (USB unplugged, emulator gone) reads
// as kGone, and the caller closes it and opens it again later.

#include <cstddef>
#include <cstdint>
#include <string>

namespace lucid::hw_bridge {

/// The termios speed constant of a baud rate; false when the rate is not one termios knows.
[[nodiscard]] bool baud_constant(int64_t baud, unsigned& speed);
/// The rates baud_constant() takes, for error messages.
[[nodiscard]] std::string supported_bauds();

class SerialPort {
 public:
  enum class Io : uint8_t { kOk, kWouldBlock, kGone };
  struct Result {
    Io io;
    std::size_t bytes;
  };

  SerialPort() = default;
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;
  SerialPort(SerialPort&& other) noexcept;
  SerialPort& operator=(SerialPort&& other) noexcept;
  ~SerialPort();

  /// Opens `path` at `baud` (a pty ignores the rate). False with `error` naming the path and
  /// the reason (missing, permission: the dialout group, busy: another bridge).
  [[nodiscard]] bool open(const std::string& path, int64_t baud, std::string& error);
  void close();
  [[nodiscard]] bool is_open() const { return fd_ >= 0; }
  [[nodiscard]] int fd() const { return fd_; }

  [[nodiscard]] Result read(uint8_t* buffer, std::size_t capacity);
  [[nodiscard]] Result write(const uint8_t* data, std::size_t size);

 private:
  int fd_ = -1;
};

}  // namespace lucid::hw_bridge
