// SPDX-License-Identifier: MIT
#include "lucid/common/toml_reader.hpp"

#include <toml++/toml.h>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <string_view>
#include <system_error>

#include "lucid/common/config_error.hpp"

namespace lucid::toml_reader {
namespace {

[[noreturn]] void fail(const std::string& origin, int64_t line, const std::string& what) {
  throw ConfigError(origin + ":" + std::to_string(line) + ": " + what);
}

int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

/// The shortest text that reads back as `v` ("0.1", not "0.10000000000000001").
std::string number_text(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  std::string out = r.ec == std::errc{} ? std::string(buf, r.ptr) : std::to_string(v);
  if (out.find_first_of(".e") == std::string::npos) out += ".0";  // a TOML float reads as one: 3.0
  return out;
}

/// A scalar as text; false for what lucid's configs never use (dates, tables, arrays).
bool scalar(const toml::node& n, std::string& text, bool& quoted) {
  quoted = false;
  if (const auto* s = n.as_string()) {
    text = s->get();
    quoted = true;
  } else if (const auto* i = n.as_integer()) {
    text = std::to_string(i->get());
  } else if (const auto* f = n.as_floating_point()) {
    text = number_text(f->get());
  } else if (const auto* b = n.as_boolean()) {
    text = b->get() ? "true" : "false";
  } else {
    return false;
  }
  return true;
}

std::string kind_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::date:
    case toml::node_type::time:
    case toml::node_type::date_time:
      return "a date or time";
    default:
      return "a value";
  }
}

Item item_of(const std::string& key, const toml::node& n, const std::string& origin) {
  Item item;
  item.key = key;
  item.line = line_of(n);
  const std::string allowed = " (lucid's configs use numbers, booleans, \"strings\" and [arrays] of them)";
  if (const auto* a = n.as_array()) {
    item.is_array = true;
    for (const auto& element : *a) {
      std::string text;
      bool quoted = false;
      if (!scalar(element, text, quoted)) {
        std::string what = "'" + key + "' holds ";
        what.append(kind_name(element)).append(" in its array").append(allowed);
        fail(origin, line_of(element), what);
      }
      item.values.push_back(text);
      item.quoted.push_back(quoted);
    }
    return item;
  }
  std::string text;
  bool quoted = false;
  if (!scalar(n, text, quoted)) fail(origin, item.line, "'" + key + "' is " + kind_name(n) + allowed);
  item.values.push_back(text);
  item.quoted.push_back(quoted);
  return item;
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
  toml::table root;
  try {
    root = toml::parse(std::string_view{text}, std::string_view{origin});
  } catch (const toml::parse_error& e) {
    std::string what(e.description());
    // The mistake people make most: a bare word where a string belongs (mode = ff).
    if (what.find("could not determine value type") != std::string::npos ||
        what.find("parsing boolean") != std::string::npos) {
      what += " (strings need double quotes: write \"text\")";
    }
    fail(origin, static_cast<int64_t>(e.source().begin.line), what);
  }
  std::vector<Item> items;
  // toml++ walks keys in sorted order: keep the error of the earliest line, not the first found.
  int error_line = 0;
  std::string error;
  const auto refuse = [&](int line, const std::string& what) {
    if (error.empty() || line < error_line) {
      error_line = line;
      error = what;
    }
  };
  const auto add = [&](const std::string& key, const toml::node& n) {
    try {
      items.push_back(item_of(key, n, origin));
    } catch (const ConfigError& e) {
      refuse(line_of(n), e.what());
    }
  };
  const auto where = [&](const toml::node& n) { return origin + ":" + std::to_string(line_of(n)) + ": "; };
  for (const auto& [key, node] : root) {
    const std::string name(key.str());
    const auto* section = node.as_table();
    if (section == nullptr) {
      add(name, node);
      continue;
    }
    if (section->is_inline()) {
      std::string what = where(node);
      what.append("'").append(name).append("' is an inline table: write it as a [").append(name).append("] section");
      refuse(line_of(node), what);
      continue;
    }
    for (const auto& [sub, value] : *section) {
      const std::string full = name + "." + std::string(sub.str());
      if (value.is_table()) {
        refuse(line_of(value),
               where(value) + "[" + full + "] is a table in a table: lucid's configs have one level of [section]");
        continue;
      }
      add(full, value);
    }
  }
  if (!error.empty()) throw ConfigError(error);
  std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.line < b.line; });
  return items;
}

}  // namespace lucid::toml_reader
