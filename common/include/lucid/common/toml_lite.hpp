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
  std::vector<bool> quoted;  ///< per value: written as a "string" (else a bare number or boolean)
  bool is_array = false;
  int line = 0;  ///< 1-based line of the key

  /// The value as written: "3.0", "\"linear\"", "[1.0, 2.0]" (for error messages).
  [[nodiscard]] std::string text() const;
};

/// Parses `text`; `origin` (a file name) prefixes every error. A leading UTF-8 byte-order mark
/// is skipped. Throws lucid::ConfigError.
std::vector<Item> parse(const std::string& text, const std::string& origin);

}  // namespace lucid::toml_lite
