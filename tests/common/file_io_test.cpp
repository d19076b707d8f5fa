// SPDX-License-Identifier: MIT
// The checked writer: a full disk (/dev/full: every write fails with ENOSPC) and a missing
// directory are IoErrors naming the path and the reason, never a silent short file; the
// process wrapper gives them their own exit code.
#include "lucid/common/file_io.hpp"

#include <gtest/gtest.h>

#include <cerrno>
#include <fstream>
#include <sstream>
#include <string>
#include <type_traits>

#include "lucid/common/process.hpp"
#include "lucid/config/config.hpp"

namespace lucid {
namespace {

static_assert(!std::is_base_of_v<ConfigError, IoError>, "an I/O error is not a configuration error");
static_assert(std::is_base_of_v<std::runtime_error, IoError>);

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(FileIo, WriteTextFileWritesTheText) {
  const std::string path = ::testing::TempDir() + "/file_io_text.txt";
  write_text_file(path, "one\ntwo\n");
  EXPECT_EQ(read_all(path), "one\ntwo\n");
}

TEST(FileIo, AFullDiskIsAnIoErrorNamingThePathAndTheReason) {
  try {
    write_text_file("/dev/full", "a few bytes that stay in the buffer until close\n");
    FAIL() << "writing /dev/full succeeded";
  } catch (const IoError& e) {
    EXPECT_EQ(e.error_number(), ENOSPC);
    EXPECT_EQ(e.path(), "/dev/full");
    EXPECT_NE(std::string(e.what()).find("/dev/full: No space left on device"), std::string::npos) << e.what();
  }
}

TEST(FileIo, TheStreamingWriterChecksEveryWriteAndTheClose) {
  FileWriter small("/dev/full");
  small.write("row 1\n");  // buffered: the failure shows at flush or close
  EXPECT_THROW(small.flush(), IoError);
  FileWriter big("/dev/full");
  const std::string chunk(1U << 16U, 'x');
  bool failed = false;
  for (int i = 0; i < 64 && !failed; ++i) {  // 4 MiB: more than the buffer
    try {
      big.write(chunk);
    } catch (const IoError& e) {
      failed = true;
      EXPECT_EQ(e.error_number(), ENOSPC) << e.what();
    }
  }
  EXPECT_TRUE(failed) << "4 MiB written to /dev/full without an error";
  FileWriter closing("/dev/full", FileWriter::Mode::kAppend);
  closing.write("x");
  EXPECT_THROW(closing.close(), IoError);
}

TEST(FileIo, AMissingDirectoryIsAnIoErrorAtOpen) {
  try {
    FileWriter w("/nonexistent-dir/out.csv");
    FAIL() << "opened a file in a missing directory";
  } catch (const IoError& e) {
    EXPECT_EQ(e.error_number(), ENOENT);
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/out.csv: No such file or directory"), std::string::npos)
        << e.what();
  }
}

TEST(FileIo, RunProcessGivesAnIoErrorItsOwnExitCode) {
  EXPECT_EQ(run_process("test", [] { return write_text_file("/dev/full", "x"), 0; }), kIoErrorExitCode);
  EXPECT_EQ(kIoErrorExitCode, 3);
  EXPECT_EQ(run_process("test", []() -> int { throw ConfigError("bad"); }), 2);
}

}  // namespace
}  // namespace lucid
