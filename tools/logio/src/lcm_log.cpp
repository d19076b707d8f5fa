// SPDX-License-Identifier: MIT
#include "lucid/tools/lcm_log.hpp"

#include <sys/mman.h>
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <stdexcept>

#include "lucid/config/config.hpp"

namespace lucid::tools {

namespace {
constexpr uint32_t kSync = 0xEDA1DA01U;
constexpr std::array<uint8_t, 4> kSyncBytes = {0xED, 0xA1, 0xDA, 0x01};
constexpr int32_t kMaxChannel = 256;                          // LCM's own limit is 63; be generous
constexpr int32_t kMaxData = 64 * 1024 * 1024;                // 64 MiB: no lucid message comes near
constexpr std::size_t kHeaderBytes = 28;                      // sync, number, timestamp, two lengths
constexpr std::size_t kSniffBytes = std::size_t{64} * 1024;   // is_lcm_log looks this far for a sync word
constexpr std::size_t kMaxPipeBytes = std::size_t{1} << 30U;  // a log from a pipe is read into memory
constexpr int64_t kListedProblems = 20;                       // damaged spots listed one by one
constexpr int64_t kMaxNumberGap = int64_t{1} << 31U;          // event numbers further apart: not a gap

uint32_t be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24U) | (uint32_t{p[1]} << 16U) | (uint32_t{p[2]} << 8U) | uint32_t{p[3]};
}
int64_t be64(const uint8_t* p) { return static_cast<int64_t>((uint64_t{be32(p)} << 32U) | uint64_t{be32(p + 4)}); }

std::string plural(int64_t n, const char* what) { return std::to_string(n) + " " + what + (n == 1 ? "" : "s"); }
}  // namespace

std::string describe(const LogDamage& d) {
  char percent[32];
  std::snprintf(percent, sizeof percent, "%.2f %%", 100.0 * d.skipped_fraction());
  return "skipped " + std::to_string(d.skipped_bytes) + " of " + std::to_string(d.file_bytes) + " bytes (" + percent +
         ") at " + plural(d.spots, "damaged spot") + ", " + plural(d.lost_events, "event") + " lost";
}

int check_damage(const std::string& tool, const std::string& path, const LogDamage& d, bool allow_damaged) {
  if (!d.any()) return 0;
  const bool over = d.skipped_fraction() > kMaxDamagedFraction;
  char limit[32];
  std::snprintf(limit, sizeof limit, "%g %%", 100.0 * kMaxDamagedFraction);
  std::string verdict;
  if (!over) {
    verdict = " (within the " + std::string(limit) + " allowed)";
  } else if (allow_damaged) {
    verdict = ": MORE THAN " + std::string(limit) + " OF THE LOG IS LOST, accepted by --allow-damaged";
  } else {
    verdict = ": more than " + std::string(limit) + " of the log is lost: failing (exit " +
              std::to_string(kDamagedLogExitCode) + "; --allow-damaged accepts it)";
  }
  std::fprintf(stderr, "%s: %s: damaged log: %s%s\n", tool.c_str(), path.c_str(), describe(d).c_str(), verdict.c_str());
  return over && !allow_damaged ? kDamagedLogExitCode : 0;
}

std::string allow_damaged_help() {
  char text[200];
  std::snprintf(text, sizeof text,
                "accept a log of which more than %g %% of the bytes are damaged and skipped (without it: exit %d); "
                "the loss is still reported",
                100.0 * kMaxDamagedFraction, kDamagedLogExitCode);
  return text;
}

bool is_lcm_log(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return false;
  std::vector<uint8_t> b(kSniffBytes);
  const std::size_t n = std::fread(b.data(), 1, b.size(), f);
  std::fclose(f);
  b.resize(n);
  if (std::search(b.begin(), b.end(), kSyncBytes.begin(), kSyncBytes.end()) != b.end()) return true;
  // Text (a CSV): no NUL and no control characters but tab, CR, LF.
  const auto binary = std::find_if(b.begin(), b.end(), [](uint8_t c) {
    return c == 0 || (c < 0x20 && c != '\t' && c != '\r' && c != '\n') || c == 0x7F;
  });
  if (binary != b.end()) {
    throw ConfigError(path + ": neither an LCM log (no sync word 0xEDA1DA01 in its first " + std::to_string(n) +
                      " bytes) nor a CSV (binary byte 0x" +
                      [](uint8_t c) {
                        char h[8];
                        std::snprintf(h, sizeof h, "%02X", c);
                        return std::string(h);
                      }(*binary) +
                      " at byte " + std::to_string(binary - b.begin()) + ")");
  }
  return false;
}

LogReader::LogReader(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr) throw std::runtime_error("cannot open LCM log '" + path + "'");
  // A regular file is mapped (no read copies: replay is I/O-bound otherwise); a pipe is read
  // into memory (so that damage can be skipped over in both).
  struct stat st {};
  if (fstat(fileno(file_), &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
    void* m =
        mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE | MAP_POPULATE, fileno(file_), 0);
    if (m != MAP_FAILED) {
      data_ = static_cast<const uint8_t*>(m);
      size_ = static_cast<std::size_t>(st.st_size);
      mapped_ = true;
      (void)madvise(m, size_, MADV_SEQUENTIAL);
    }
  }
  if (!mapped_) {
    std::array<uint8_t, 1U << 16U> chunk{};
    std::size_t n = 0;
    while ((n = std::fread(chunk.data(), 1, chunk.size(), file_)) > 0) {
      owned_.insert(owned_.end(), chunk.begin(), chunk.begin() + static_cast<std::ptrdiff_t>(n));
      if (owned_.size() > kMaxPipeBytes) {
        throw std::runtime_error("LCM log '" + path + "' is not a regular file and longer than " +
                                 std::to_string(kMaxPipeBytes >> 20U) + " MiB (give a file)");
      }
    }
    if (std::ferror(file_) != 0) throw IoError(path, errno, "read");
    data_ = owned_.data();
    size_ = owned_.size();
  }
}

LogReader::~LogReader() {
  if (mapped_) munmap(const_cast<uint8_t*>(data_), size_);
  if (file_ != nullptr) std::fclose(file_);
}

LogDamage LogReader::damage() const {
  LogDamage d;
  d.file_bytes = static_cast<int64_t>(size_);
  d.skipped_bytes = skipped_bytes_;
  d.spots = spots_;
  d.lost_events = lost_events_ + spots_in_gap_;  // a damaged end: at least one event per spot
  return d;
}

std::size_t LogReader::find_sync(std::size_t from) const {
  if (from >= size_) return size_;
  const uint8_t* end = data_ + size_;
  const uint8_t* at = std::search(data_ + from, end, kSyncBytes.begin(), kSyncBytes.end());
  return at == end ? size_ : static_cast<std::size_t>(at - data_);
}

bool LogReader::resync(std::size_t start, const std::string& what) {
  const std::size_t next = find_sync(start + 1);
  const std::size_t skipped = next - start;
  if (++spots_ <= kListedProblems) {
    problems_.push_back("byte " + std::to_string(start) + ": " + what + ", skipped " + std::to_string(skipped) +
                        (next >= size_ ? " bytes to the end of the file" : " bytes to the next sync word"));
  } else if (spots_ == kListedProblems + 1) {
    problems_.emplace_back("more damaged spots are not listed (see the counts)");
  }
  skipped_bytes_ += static_cast<int64_t>(skipped);
  ++spots_in_gap_;
  offset_ = next;
  return next < size_;
}

bool LogReader::next(LogEvent& event) {
  while (offset_ < size_) {
    const std::size_t start = offset_;
    const std::size_t left = size_ - start;
    const uint8_t* p = data_ + start;
    if (left < 4) {
      resync(start, "file ends inside a sync word (cut log)");  // no sync word fits after it
      break;
    }
    if (be32(p) != kSync) {
      if (!resync(start, "bad sync word")) break;
      continue;
    }
    if (left < kHeaderBytes) {
      // A sync word may follow inside those bytes (a damaged header): it is looked at too, so
      // every byte is either in an event or counted as skipped.
      if (!resync(start, "file ends inside an event header (cut log)")) break;
      continue;
    }
    const int64_t number = be64(p + 4);
    const int64_t timestamp = be64(p + 12);
    const auto channel_len = static_cast<int32_t>(be32(p + 20));
    const auto data_len = static_cast<int32_t>(be32(p + 24));
    if (channel_len <= 0 || channel_len > kMaxChannel || data_len < 0 || data_len > kMaxData) {
      resync(start, "event " + std::to_string(number) + " has implausible lengths (channel " +
                        std::to_string(channel_len) + ", data " + std::to_string(data_len) + ")");
      continue;
    }
    const std::size_t total = kHeaderBytes + static_cast<std::size_t>(channel_len) + static_cast<std::size_t>(data_len);
    if (total > left) {
      resync(start, "event " + std::to_string(number) + " (channel " + std::to_string(channel_len) + " and data " +
                        std::to_string(data_len) + " bytes) is cut off by the end of the file (" +
                        std::to_string(left) + " bytes left: a cut log, or a damaged length)");
      continue;
    }
    event.channel.assign(reinterpret_cast<const char*>(p + kHeaderBytes), static_cast<std::size_t>(channel_len));
    const uint8_t* message = p + kHeaderBytes + channel_len;
    const auto len = static_cast<std::size_t>(data_len);
    if (copy_data_) {
      event.data.assign(message, message + len);
      event.bytes = event.data.data();
    } else {
      event.data.clear();
      event.bytes = message;
    }
    event.size = len;
    event.number = number;
    event.timestamp_us = timestamp;
    event.offset = static_cast<int64_t>(start);
    offset_ = start + total;
    if (spots_in_gap_ > 0) {
      // lcm-logger numbers its events 0, 1, 2, ...: the gap says how many the damage took.
      // The numbers are the file's (any int64): a difference that overflows is no gap either.
      int64_t gap = have_number_ ? -1 : number;
      int64_t diff = 0;
      if (have_number_ && !__builtin_sub_overflow(number, last_number_, &diff) && diff > 0) gap = diff - 1;
      lost_events_ += gap >= 0 && gap < kMaxNumberGap ? gap : spots_in_gap_;
      spots_in_gap_ = 0;
    }
    have_number_ = true;
    last_number_ = number;
    ++events_;
    return true;
  }
  return false;
}

LogWriter::LogWriter(const std::string& path, bool append)
    : file_(path, append ? FileWriter::Mode::kAppend : FileWriter::Mode::kTruncate) {}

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
  file_.write(header.data(), header.size());
  file_.write(channel.data(), channel.size());
  file_.write(data, size);
  ++events_;
}

void LogWriter::close() { file_.close(); }

void LogWriter::throw_encode_error(const std::string& channel) const {
  throw std::runtime_error("cannot encode a message for '" + channel + "' in '" + file_.path() + "'");
}

}  // namespace lucid::tools
