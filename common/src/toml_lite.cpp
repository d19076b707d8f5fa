// SPDX-License-Identifier: MIT
#include "lucid/common/toml_lite.hpp"

#include <cctype>
#include <cstdio>
#include <set>
#include <sstream>
#include <string_view>

#include "lucid/common/config.hpp"

namespace lucid::toml_lite {
namespace {

std::string trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r");
  if (begin == std::string::npos) return {};
  const auto end = s.find_last_not_of(" \t\r");
  return s.substr(begin, end - begin + 1);
}

// Removes a # comment that is not inside a "string".
std::string strip_comment(const std::string& line) {
  bool in_string = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    if (line[i] == '"') in_string = !in_string;
    if (line[i] == '#' && !in_string) return line.substr(0, i);
  }
  return line;
}

bool valid_key(const std::string& key) {
  if (key.empty()) return false;
  for (const char c : key) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  }
  return true;
}

// A key as the user sees it, with invisible and non-ASCII bytes shown (\xEF: a stray
// byte-order mark, a non-breaking space, ...).
std::string visible(const std::string& s) {
  std::string out;
  bool odd = false;
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u >= 0x7F) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02X", u);
      out += hex;
      odd = true;
    } else {
      out += c;
    }
  }
  return "'" + out + "'" + (odd ? " (it contains invisible or non-ASCII bytes, shown as \\xHH)" : "");
}

[[noreturn]] void fail(const std::string& origin, int line, const std::string& what) {
  throw ConfigError(origin + ":" + std::to_string(line) + ": " + what);
}

std::string scalar(const std::string& raw, const std::string& origin, int line, bool& quoted) {
  std::string v = trim(raw);
  if (v.empty()) fail(origin, line, "missing value");
  quoted = v.front() == '"';
  if (quoted) {
    if (v.size() < 2 || v.back() != '"' || v.find('"', 1) != v.size() - 1) {
      fail(origin, line, "malformed string " + v + " (write \"text\", no embedded quotes)");
    }
    return v.substr(1, v.size() - 2);
  }
  // Bare values are numbers or booleans; anything else is a string and needs quotes.
  const bool boolean = v == "true" || v == "false";
  const bool numeric = std::isdigit(static_cast<unsigned char>(v.front())) || v.front() == '+' || v.front() == '-' ||
                       v.front() == '.' || v == "inf" || v == "nan";
  if ((!boolean && !numeric) || v.find_first_of(" \t\"[]{}=") != std::string::npos) {
    fail(origin, line, "malformed value '" + v + "' (strings need double quotes)");
  }
  return v;
}

}  // namespace

std::string Item::text() const {
  std::string out;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const bool q = i < quoted.size() && quoted[i];
    out += (i > 0 ? ", " : "") + (q ? "\"" + values[i] + "\"" : values[i]);
  }
  return is_array ? "[" + out + "]" : out;
}

std::vector<Item> parse(const std::string& text, const std::string& origin) {
  std::vector<Item> items;
  std::set<std::string> seen;
  std::set<std::string> sections;
  std::string section;
  constexpr std::string_view kBom = "\xEF\xBB\xBF";  // editors on Windows write one
  std::istringstream in(text.compare(0, kBom.size(), kBom) == 0 ? text.substr(kBom.size()) : text);
  std::string raw_line;
  int line_no = 0;
  while (std::getline(in, raw_line)) {
    ++line_no;
    std::string line = trim(strip_comment(raw_line));
    if (line.empty()) continue;
    if (line.front() == '[') {
      if (line.back() != ']' || line.size() < 3 || line[1] == '[') {
        fail(origin, line_no, "malformed section header '" + line + "' (write [name])");
      }
      section = trim(line.substr(1, line.size() - 2));
      if (!valid_key(section)) fail(origin, line_no, "invalid section name " + visible(section));
      if (!sections.insert(section).second) {
        fail(origin, line_no, "section [" + section + "] appears twice");
      }
      continue;
    }
    const auto eq = line.find('=');
    if (eq == std::string::npos) fail(origin, line_no, "expected 'key = value', got '" + line + "'");
    const std::string key = trim(line.substr(0, eq));
    if (!valid_key(key)) fail(origin, line_no, "invalid key " + visible(key) + " (allowed: letters, digits, _ and -)");
    Item item;
    item.key = section.empty() ? key : section + ".";
    if (!section.empty()) item.key += key;
    item.line = line_no;
    std::string value = trim(line.substr(eq + 1));
    if (!value.empty() && value.front() == '[') {
      item.is_array = true;
      // Arrays may continue over the following lines until the closing bracket.
      while (value.back() != ']') {
        if (!std::getline(in, raw_line)) fail(origin, item.line, "array of '" + item.key + "' not closed");
        ++line_no;
        value += " " + trim(strip_comment(raw_line));
        value = trim(value);
      }
      const std::string body = trim(value.substr(1, value.size() - 2));
      if (!body.empty()) {
        std::string element;
        std::istringstream elements(body);
        while (std::getline(elements, element, ',')) {
          if (trim(element).empty() && elements.eof()) break;  // trailing comma
          bool quoted = false;
          item.values.push_back(scalar(element, origin, item.line, quoted));
          item.quoted.push_back(quoted);
        }
      }
    } else {
      bool quoted = false;
      item.values.push_back(scalar(value, origin, line_no, quoted));
      item.quoted.push_back(quoted);
    }
    if (!seen.insert(item.key).second) fail(origin, item.line, "key '" + item.key + "' set twice");
    items.push_back(std::move(item));
  }
  return items;
}

}  // namespace lucid::toml_lite
