// SPDX-License-Identifier: MIT
#include "lucid/hw_bridge/serial_port.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace lucid::hw_bridge {

namespace {

struct BaudEntry {
  int64_t baud;
  speed_t speed;
};

constexpr BaudEntry kBauds[] = {{9600, B9600},       {19200, B19200},     {38400, B38400},     {57600, B57600},
                                {115200, B115200},   {230400, B230400},   {460800, B460800},   {500000, B500000},
                                {576000, B576000},   {921600, B921600},   {1000000, B1000000}, {1152000, B1152000},
                                {1500000, B1500000}, {2000000, B2000000}, {2500000, B2500000}, {3000000, B3000000},
                                {3500000, B3500000}, {4000000, B4000000}};

bool gone(int err) { return err == EIO || err == ENXIO || err == ENODEV || err == EBADF || err == EPIPE; }

}  // namespace

bool baud_constant(int64_t baud, unsigned& speed) {
  for (const BaudEntry& e : kBauds) {
    if (e.baud == baud) {
      speed = e.speed;
      return true;
    }
  }
  return false;
}

std::string supported_bauds() {
  std::string out;
  for (const BaudEntry& e : kBauds) out += (out.empty() ? "" : ", ") + std::to_string(e.baud);
  return out;
}

SerialPort::SerialPort(SerialPort&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}

SerialPort& SerialPort::operator=(SerialPort&& other) noexcept {
  if (this != &other) {
    close();
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

SerialPort::~SerialPort() { close(); }

bool SerialPort::open(const std::string& path, int64_t baud, std::string& error) {
  close();
  unsigned speed = 0;
  if (!baud_constant(baud, speed)) {
    error = "baud " + std::to_string(baud) + " is not one of " + supported_bauds();
    return false;
  }
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    error = path + ": " + std::strerror(err);
    if (err == EACCES) error += " (add yourself to the dialout group, or install a udev rule: see README)";
    return false;
  }
  if (::ioctl(fd, TIOCEXCL) != 0) {
    error = path + ": cannot open exclusively: " + std::strerror(errno);
    ::close(fd);
    return false;
  }
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) {
    error = path + ": not a terminal (" + std::strerror(errno) + ")";
    ::close(fd);
    return false;
  }
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB | PARENB);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  if (::cfsetispeed(&tio, speed) != 0 || ::cfsetospeed(&tio, speed) != 0 || ::tcsetattr(fd, TCSANOW, &tio) != 0) {
    error = path + ": cannot set raw mode at " + std::to_string(baud) + " baud: " + std::strerror(errno);
    ::close(fd);
    return false;
  }
  ::tcflush(fd, TCIOFLUSH);  // nothing of a previous connection
  fd_ = fd;
  return true;
}

void SerialPort::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

SerialPort::Result SerialPort::read(uint8_t* buffer, std::size_t capacity) {
  if (fd_ < 0) return {Io::kGone, 0};
  const ssize_t n = ::read(fd_, buffer, capacity);
  if (n > 0) return {Io::kOk, static_cast<std::size_t>(n)};
  if (n == 0) return {Io::kWouldBlock, 0};  // VMIN = 0: no data (a pty's hang-up reads as EIO)
  if (errno == EAGAIN || errno == EINTR) return {Io::kWouldBlock, 0};
  return {gone(errno) ? Io::kGone : Io::kWouldBlock, 0};
}

SerialPort::Result SerialPort::write(const uint8_t* data, std::size_t size) {
  if (fd_ < 0) return {Io::kGone, 0};
  const ssize_t n = ::write(fd_, data, size);
  if (n >= 0) return {Io::kOk, static_cast<std::size_t>(n)};
  if (errno == EAGAIN || errno == EINTR) return {Io::kWouldBlock, 0};
  return {gone(errno) ? Io::kGone : Io::kWouldBlock, 0};
}

}  // namespace lucid::hw_bridge
