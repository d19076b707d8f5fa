// SPDX-License-Identifier: MIT
#include "lucid/common/file_io.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace lucid {

namespace {
constexpr std::size_t kBufferBytes = 1U << 20U;  // fewer system calls for big logs and CSVs

std::string describe(const std::string& path, int error_number, const std::string& action) {
  return path + ": " + std::strerror(error_number) + " (" + action + ")";
}
}  // namespace

IoError::IoError(const std::string& path, int error_number, const std::string& action)
    : std::runtime_error(describe(path, error_number, action)), path_(path), error_number_(error_number) {}

FileWriter::FileWriter(std::string path, Mode mode) : path_(std::move(path)) {
  errno = 0;
  file_ = std::fopen(path_.c_str(), mode == Mode::kAppend ? "ab" : "wb");
  if (file_ == nullptr) throw IoError(path_, errno, "open for writing");
  std::setvbuf(file_, nullptr, _IOFBF, kBufferBytes);
}

FileWriter::~FileWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void FileWriter::write(const void* data, std::size_t size) {
  if (file_ == nullptr) throw IoError(path_, EBADF, "write after close");
  if (size == 0) return;
  errno = 0;
  const std::size_t n = fwrite_unlocked(data, 1, size, file_);  // one writer per file: no stdio lock
  if (n != size) throw IoError(path_, errno != 0 ? errno : EIO, "write");
  bytes_ += n;
}

void FileWriter::flush() {
  if (file_ == nullptr) throw IoError(path_, EBADF, "flush after close");
  errno = 0;
  if (std::fflush(file_) != 0) throw IoError(path_, errno != 0 ? errno : EIO, "write");
}

void FileWriter::close() {
  if (file_ == nullptr) return;
  std::FILE* f = std::exchange(file_, nullptr);
  errno = 0;
  if (std::fflush(f) != 0) {
    const int e = errno != 0 ? errno : EIO;
    std::fclose(f);
    throw IoError(path_, e, "write");
  }
  struct stat st {};
  // A regular file's data is on the disk; devices and pipes (/dev/full, -) cannot sync.
  if (fstat(fileno(f), &st) == 0 && S_ISREG(st.st_mode) && fsync(fileno(f)) != 0) {
    const int e = errno;
    std::fclose(f);
    throw IoError(path_, e, "sync");
  }
  errno = 0;
  if (std::fclose(f) != 0) throw IoError(path_, errno != 0 ? errno : EIO, "close");
}

void write_text_file(const std::string& path, std::string_view text) {
  FileWriter w(path);
  w.write(text);
  w.close();
}

}  // namespace lucid
