// SPDX-License-Identifier: MIT
// What several subcommands print or need the same way.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>

#include "commands.hpp"
#include "lucid/config/config.hpp"

namespace lucid::tools {

void report_skipped_rows(const std::string& tool, const CsvTable& t, const std::string& path) {
  if (t.skipped == 0) return;
  std::fprintf(stderr, "%s: %s: skipped %zu bad rows (%zu of them time outliers), e.g.:\n", tool.c_str(), path.c_str(),
               t.skipped, t.outliers);
  for (const auto& p : t.problems) std::fprintf(stderr, "  %s\n", p.c_str());
}

/// A session id that stays the same across calls by one user on one host (so `arm` and a later
/// `disarm` come from the same session): LUCID_SESSION if set, else a hash of user@host.
int64_t default_session() {
  if (const char* env = std::getenv("LUCID_SESSION"); env != nullptr && *env != '\0') {
    char* end = nullptr;
    const long long v = std::strtoll(env, &end, 10);
    if (*end != '\0' || v == 0) throw ConfigError(std::string("LUCID_SESSION: '") + env + "' is not a nonzero integer");
    return v;
  }
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  const char* user = std::getenv("USER");
  const std::string who = std::string(user != nullptr ? user : "?") + "@" + host;
  const auto h = static_cast<int64_t>(std::hash<std::string>{}(who)&0x7fffffffffffLL);
  return h == 0 ? 1 : h;
}

}  // namespace lucid::tools
