// SPDX-License-Identifier: MIT
// Runs a fuzz target's LLVMFuzzerTestOneInput over files, without libFuzzer: the regression test
// of every corpus and every crash found, in any build (GCC too). Usage: PROGRAM PATH... where a
// PATH is a file or a directory of files (dot files are skipped). Fails when no input was run;
// a property violation aborts, after the name of the input that broke it.
#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size);

namespace {

const char* g_current = "";

extern "C" void on_fatal(int sig) {
  const char* what = "fuzz replay: the input that failed: ";
  (void)!write(2, what, std::strlen(what));
  (void)!write(2, g_current, std::strlen(g_current));
  (void)!write(2, "\n", 1);
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

bool collect(const std::string& path, std::vector<std::string>& files) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) {
    std::fprintf(stderr, "fuzz replay: '%s' does not exist (give files or directories of inputs)\n", path.c_str());
    return false;
  }
  if (!S_ISDIR(st.st_mode)) {
    files.push_back(path);
    return true;
  }
  DIR* d = opendir(path.c_str());
  if (d == nullptr) return false;
  std::vector<std::string> names;
  while (const dirent* e = readdir(d)) {
    if (e->d_name[0] != '.') names.emplace_back(e->d_name);
  }
  closedir(d);
  std::sort(names.begin(), names.end());
  for (const auto& n : names) {
    const std::string f = path + "/" + n;
    struct stat fs {};
    if (stat(f.c_str(), &fs) != 0 || !S_ISREG(fs.st_mode)) {
      std::fprintf(stderr, "fuzz replay: '%s' is not a regular file (a directory of inputs holds files only)\n",
                   f.c_str());
      return false;
    }
    files.push_back(f);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    if (!collect(argv[i], files)) return 2;
  }
  if (files.empty()) {
    std::fprintf(stderr, "fuzz replay: no inputs (usage: %s FILE_OR_DIR...)\n", argv[0]);
    return 2;
  }
  for (const int sig : {SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL}) std::signal(sig, on_fatal);
  std::vector<uint8_t> bytes;
  for (const auto& f : files) {
    g_current = f.c_str();
    std::FILE* in = std::fopen(f.c_str(), "rb");
    if (in == nullptr) {
      std::fprintf(stderr, "fuzz replay: cannot read '%s': %s\n", f.c_str(), std::strerror(errno));
      return 2;
    }
    bytes.clear();
    int c = 0;
    while ((c = std::fgetc(in)) != EOF) bytes.push_back(static_cast<uint8_t>(c));
    const bool read_error = std::ferror(in) != 0;
    std::fclose(in);
    if (read_error) {
      std::fprintf(stderr, "fuzz replay: cannot read '%s'\n", f.c_str());
      return 2;
    }
    // As libFuzzer: never a null pointer, also for an empty input.
    static const uint8_t kNoBytes[1] = {0};
    LLVMFuzzerTestOneInput(bytes.empty() ? kNoBytes : bytes.data(), bytes.size());
  }
  std::printf("fuzz replay: %zu inputs, no property violated\n", files.size());
  return 0;
}
