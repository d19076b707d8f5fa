// SPDX-License-Identifier: MIT
#include "lucid/tools/lcm_log.hpp"

#include <sys/mman.h>
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <stdexcept>

namespace lucid::tools {

namespace {
constexpr uint32_t kSync = 0xEDA1DA01U;
constexpr int32_t kMaxChannel = 256;             // LCM's own limit is 63; be generous
constexpr int32_t kMaxData = 256 * 1024 * 1024;  // 256 MiB
constexpr std::size_t kBufferBytes = 1U << 20U;  // stdio buffer: fewer system calls on big logs

uint32_t be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24U) | (uint32_t{p[1]} << 16U) | (uint32_t{p[2]} << 8U) | uint32_t{p[3]};
}
int64_t be64(const uint8_t* p) { return static_cast<int64_t>((uint64_t{be32(p)} << 32U) | uint64_t{be32(p + 4)}); }
}  // namespace

bool is_lcm_log(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return false;
  std::array<uint8_t, 4> b{};
  const bool magic = std::fread(b.data(), 1, 4, f) == 4 && be32(b.data()) == kSync;
  std::fclose(f);
  return magic;
}

LogReader::LogReader(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr) throw std::runtime_error("cannot open LCM log '" + path + "'");
  // A regular file is mapped (no read copies: replay is I/O-bound otherwise); a pipe is read.
  struct stat st {};
  if (fstat(fileno(file_), &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
    void* m =
        mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE | MAP_POPULATE, fileno(file_), 0);
    if (m != MAP_FAILED) {
      map_ = static_cast<const uint8_t*>(m);
      map_size_ = static_cast<std::size_t>(st.st_size);
      (void)madvise(m, map_size_, MADV_SEQUENTIAL);
    }
  }
  if (map_ == nullptr) std::setvbuf(file_, nullptr, _IOFBF, kBufferBytes);
}

LogReader::~LogReader() {
  if (map_ != nullptr) munmap(const_cast<uint8_t*>(map_), map_size_);
  if (file_ != nullptr) std::fclose(file_);
}

bool LogReader::read_exact(void* buf, std::size_t n) {
  std::size_t got = 0;
  if (map_ != nullptr) {
    const auto at = static_cast<std::size_t>(offset_);
    got = at < map_size_ ? std::min(n, map_size_ - at) : 0;
    if (got > 0) std::memcpy(buf, map_ + at, got);
  } else {
    got = fread_unlocked(buf, 1, n, file_);  // one reader per file: no stdio lock
  }
  offset_ += static_cast<int64_t>(got);
  return got == n;
}

const uint8_t* LogReader::take(std::size_t n, uint8_t* scratch) {
  if (map_ == nullptr) return read_exact(scratch, n) ? scratch : nullptr;
  const auto at = static_cast<std::size_t>(offset_);
  if (at > map_size_ || map_size_ - at < n) {
    offset_ = static_cast<int64_t>(std::max(at, map_size_));
    return nullptr;
  }
  offset_ += static_cast<int64_t>(n);
  return map_ + at;
}

int LogReader::next_byte() {
  if (map_ == nullptr) return std::fgetc(file_);
  const auto at = static_cast<std::size_t>(offset_);
  return at < map_size_ ? map_[at] : EOF;
}

bool LogReader::next(LogEvent& event) {
  for (;;) {
    const int64_t start = offset_;
    std::array<uint8_t, 4> sync_buffer{};
    const uint8_t* sync = take(4, sync_buffer.data());
    if (sync == nullptr) {
      if (offset_ != start) problems_.push_back("byte " + std::to_string(start) + ": file ends inside a sync word");
      return false;
    }
    if (be32(sync) != kSync) {
      // Scan byte by byte for the next sync word.
      uint32_t window = be32(sync);
      int64_t skipped = 0;
      int c = 0;
      while ((c = next_byte()) != EOF) {
        ++offset_;
        ++skipped;
        window = (window << 8U) | static_cast<uint32_t>(c);
        if (window == kSync) break;
      }
      problems_.push_back("byte " + std::to_string(start) + ": bad sync word, skipped " + std::to_string(skipped) +
                          (c == EOF ? " bytes to the end of the file" : " bytes to the next event"));
      if (c == EOF) return false;
    }
    const int64_t event_start = offset_ - 4;
    std::array<uint8_t, 24> header_buffer{};
    const uint8_t* header = take(header_buffer.size(), header_buffer.data());
    if (header == nullptr) {
      problems_.push_back("byte " + std::to_string(event_start) + ": file ends inside an event header (cut log)");
      return false;
    }
    const int64_t number = be64(header);
    const int64_t timestamp = be64(header + 8);
    const auto channel_len = static_cast<int32_t>(be32(header + 16));
    const auto data_len = static_cast<int32_t>(be32(header + 20));
    if (channel_len <= 0 || channel_len > kMaxChannel || data_len < 0 || data_len > kMaxData) {
      problems_.push_back("byte " + std::to_string(event_start) + ": event " + std::to_string(number) +
                          " has implausible lengths (channel " + std::to_string(channel_len) + ", data " +
                          std::to_string(data_len) + "): skipped to the next sync word");
      continue;  // the next iteration scans for a sync word from here
    }
    const auto channel_size = static_cast<std::size_t>(channel_len);
    bool channel_ok = false;
    if (map_ != nullptr) {  // in place: no scratch needed
      const uint8_t* channel = take(channel_size, nullptr);
      channel_ok = channel != nullptr;
      if (channel_ok) event.channel.assign(reinterpret_cast<const char*>(channel), channel_size);
    } else {
      event.channel.assign(channel_size, '\0');
      channel_ok = read_exact(event.channel.data(), channel_size);
    }
    if (!channel_ok) {
      problems_.push_back("byte " + std::to_string(event_start) + ": event " + std::to_string(number) +
                          " is cut off by the end of the file (inside its channel name)");
      return false;
    }
    const auto len = static_cast<std::size_t>(data_len);
    const auto cut = [&] {
      problems_.push_back("byte " + std::to_string(event_start) + ": event " + std::to_string(number) + " on '" +
                          event.channel + "' is cut off by the end of the file (" + std::to_string(data_len) +
                          " data bytes expected)");
      return false;
    };
    if (map_ != nullptr && !copy_data_) {  // a view into the mapped file
      if (static_cast<std::size_t>(offset_) + len > map_size_) {
        offset_ = static_cast<int64_t>(map_size_);
        return cut();
      }
      event.data.clear();
      event.bytes = map_ + offset_;
      offset_ += data_len;
    } else {
      event.data.resize(len);
      if (!read_exact(event.data.data(), len)) return cut();
      event.bytes = event.data.data();
    }
    event.size = len;
    event.number = number;
    event.timestamp_us = timestamp;
    event.offset = event_start;
    ++events_;
    return true;
  }
}

LogWriter::LogWriter(const std::string& path, bool append) : path_(path) {
  file_ = std::fopen(path.c_str(), append ? "ab" : "wb");
  if (file_ == nullptr) throw std::runtime_error("cannot write LCM log '" + path + "'");
  std::setvbuf(file_, nullptr, _IOFBF, kBufferBytes);
}

LogWriter::~LogWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void LogWriter::write(int64_t timestamp_us, const std::string& channel, const uint8_t* data, std::size_t size) {
  std::array<uint8_t, 28> header{};
  const auto put32 = [&](std::size_t at, uint32_t v) {
    for (std::size_t i = 0; i < 4; ++i) header[at + i] = static_cast<uint8_t>(v >> (24U - 8U * i));
  };
  const auto put64 = [&](std::size_t at, int64_t v) {
    put32(at, static_cast<uint32_t>(static_cast<uint64_t>(v) >> 32U));
    put32(at + 4, static_cast<uint32_t>(static_cast<uint64_t>(v) & 0xFFFFFFFFU));
  };
  put32(0, kSync);
  put64(4, events_);
  put64(12, timestamp_us);
  put32(20, static_cast<uint32_t>(channel.size()));
  put32(24, static_cast<uint32_t>(size));
  bool ok = fwrite_unlocked(header.data(), 1, header.size(), file_) == header.size();
  ok = ok && fwrite_unlocked(channel.data(), 1, channel.size(), file_) == channel.size();
  ok = ok && (size == 0 || fwrite_unlocked(data, 1, size, file_) == size);
  failed_ = failed_ || !ok;
  ++events_;
}

void LogWriter::close() {
  if (file_ == nullptr) return;
  const bool ok = std::fflush(file_) == 0 && !failed_;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!ok || !closed) throw std::runtime_error("error writing LCM log '" + path_ + "' (disk full?)");
}

void LogWriter::throw_encode_error(const std::string& channel) const {
  throw std::runtime_error("cannot encode a message for '" + channel + "' in '" + path_ + "'");
}

}  // namespace lucid::tools
