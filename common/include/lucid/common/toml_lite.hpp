// SPDX-License-Identifier: MIT
#pragma once
// A strict reader for the TOML subset lucid's config files use: [section] headers,
// `key = value` with numbers, booleans, "strings" and [arrays] of those (arrays may span lines),
// and # comments. Anything else is an error with file:line. Setup-time only (throws).

#include <string>
#include <vector>

namespace lucid::toml_lite {

/// One `key = value` line. Values are unquoted; arrays give one element per entry.
struct Item {
  std::string key;  ///< "section.key" ("key" outside any section)
  std::vector<std::string> values;
  bool is_array = false;
  int line = 0;  ///< 1-based line of the key
};

/// Parses `text`; `origin` (a file name) prefixes every error. Throws lucid::ConfigError.
std::vector<Item> parse(const std::string& text, const std::string& origin);

}  // namespace lucid::toml_lite
