// SPDX-License-Identifier: MIT
#pragma once
// lucid's config files through toml++ (Debian libtomlplusplus-dev), flattened to the
// `section.key = value` items the ConfigSchema checks. A TOML syntax error, and anything lucid's
// configs do not use (tables nested deeper than [section], inline tables, dates and times,
// arrays of arrays), is a ConfigError with file:line. Setup-time only (throws).

#include <string>
#include <vector>

namespace lucid::toml_reader {

/// One `key = value`. Values are given as text; arrays give one element per entry.
struct Item {
  std::string key;  ///< "section.key" ("key" outside any section)
  std::vector<std::string> values;
  std::vector<bool> quoted;  ///< per value: a TOML string (else a number or a boolean)
  bool is_array = false;
  int line = 0;  ///< 1-based line of the key

  /// The value as TOML: "3.0", "\"linear\"", "[1.0, 2.0]" (for error messages).
  [[nodiscard]] std::string text() const;
};

/// Parses `text` in file order; `origin` (a file name) prefixes every error. A leading UTF-8
/// byte-order mark is skipped. Throws lucid::ConfigError.
std::vector<Item> parse(const std::string& text, const std::string& origin);

}  // namespace lucid::toml_reader
