// SPDX-License-Identifier: MIT
// What several subcommands print the same way.
#include <cstdio>

#include "commands.hpp"

namespace lucid::tools {

void report_skipped_rows(const std::string& tool, const CsvTable& t, const std::string& path) {
  if (t.skipped == 0) return;
  std::fprintf(stderr, "%s: %s: skipped %zu bad rows (%zu of them time outliers), e.g.:\n", tool.c_str(), path.c_str(),
               t.skipped, t.outliers);
  for (const auto& p : t.problems) std::fprintf(stderr, "  %s\n", p.c_str());
}

}  // namespace lucid::tools
