// SPDX-License-Identifier: MIT
#include "lucid/common/params.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <sstream>

#include "lucid/common/toml_reader.hpp"

namespace lucid {
namespace {

/// The shortest text that reads back as exactly `v` (std::to_chars), kept a TOML float.
std::string format_double(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  std::string s(buf, r.ec == std::errc() ? r.ptr : buf);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string join(const std::vector<std::string>& parts, const std::string& sep) {
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) out += (i ? sep : "") + parts[i];
  return out;
}

double parse_double(const std::string& text) {
  if (text.empty()) throw ConfigError("empty value, expected a number");
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  // Overflow is refused; underflow (ERANGE with the nearest subnormal or zero) is a number.
  if (end != text.c_str() + text.size() || (errno == ERANGE && std::isinf(v))) {
    throw ConfigError("'" + text + "' is not a number");
  }
  if (!std::isfinite(v)) throw ConfigError("'" + text + "' is not a finite number");
  return v;
}

int64_t parse_int(const std::string& text) {
  if (text.empty()) throw ConfigError("empty value, expected an integer");
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (end != text.c_str() + text.size() || errno == ERANGE) {
    throw ConfigError("'" + text + "' is not an integer");
  }
  return static_cast<int64_t>(v);
}

bool parse_bool(const std::string& text) {
  if (text == "true") return true;
  if (text == "false") return false;
  throw ConfigError("'" + text + "' is not a boolean (allowed: true, false)");
}

const std::string& single(const std::vector<std::string>& inputs) {
  if (inputs.size() != 1) throw ConfigError("expected one value, got an array");
  return inputs.front();
}

std::string describe(const Range& r, const std::string& unit) {
  std::ostringstream os;
  os << (r.min_open ? "(" : "[") << r.min << ", " << r.max << "]" << (unit.empty() ? "" : " " + unit);
  return os.str();
}

void check_range(double v, const Range& r) {
  const bool low_ok = r.min_open ? v > r.min : v >= r.min;
  if (!low_ok || v > r.max) {
    throw ConfigError("value " + format_double(v) + " is out of range");
  }
}

std::vector<std::string> split_cli_array(const std::string& text) {
  std::string body = text;
  if (body.size() >= 2 && body.front() == '[' && body.back() == ']') {
    body = body.substr(1, body.size() - 2);
  }
  std::vector<std::string> out;
  std::string part;
  std::istringstream in(body);
  while (std::getline(in, part, ',')) {
    const auto b = part.find_first_not_of(" \t\"");
    const auto e = part.find_last_not_of(" \t\"");
    out.push_back(b == std::string::npos ? std::string{} : part.substr(b, e - b + 1));
  }
  if (out.size() == 1 && out.front().empty()) out.clear();
  return out;
}

/// What kind of TOML value `item` is, for "got ..." in messages.
std::string written_kind(const toml_reader::Item& item) {
  if (item.is_array) return "an array";
  if (!item.quoted.empty() && item.quoted.front()) return "a string";
  const std::string& v = item.values.front();
  return v == "true" || v == "false" ? "a boolean" : "a number";
}

/// Throws ConfigError (without the key) when `item` is not of `kind`.
void check_kind(const toml_reader::Item& item, ConfigKind kind) {
  const bool array_wanted = kind == ConfigKind::kNumberArray || kind == ConfigKind::kStringArray;
  const bool quotes_wanted = kind == ConfigKind::kString || kind == ConfigKind::kStringArray;
  bool ok = item.is_array == array_wanted;
  for (std::size_t i = 0; ok && i < item.values.size(); ++i) {
    const bool q = i < item.quoted.size() && item.quoted[i];
    const bool boolean = !q && (item.values[i] == "true" || item.values[i] == "false");
    ok = q == quotes_wanted && (quotes_wanted || boolean == (kind == ConfigKind::kBoolean));
  }
  if (!ok) {
    std::string got = written_kind(item);
    if (item.is_array && !array_wanted) got = "an array";
    if (item.is_array && array_wanted) got = "an array with an element of another type";
    throw ConfigError(item.text() + " is " + got + ", not " + lucid::describe(kind));
  }
}

}  // namespace

std::string describe(ConfigKind kind) {
  switch (kind) {
    case ConfigKind::kNumber:
      return "a number";
    case ConfigKind::kInteger:
      return "an integer";
    case ConfigKind::kBoolean:
      return "a boolean (true or false, no quotes)";
    case ConfigKind::kString:
      return "a \"string\" in double quotes";
    case ConfigKind::kNumberArray:
      return "an array of numbers [1.0, 2.0]";
    case ConfigKind::kStringArray:
      return "an array of \"strings\" [\"a\", \"b\"]";
  }
  return "?";
}

namespace params {

double parse_number(const std::vector<std::string>& in, const Range& range) {
  const double v = parse_double(single(in));
  check_range(v, range);
  return v;
}

int64_t parse_integer(const std::vector<std::string>& in, int64_t min, int64_t max) {
  const int64_t v = parse_int(single(in));
  if (v < min || v > max) throw ConfigError("value " + std::to_string(v) + " is out of range");
  return v;
}

bool parse_flag(const std::vector<std::string>& in) { return parse_bool(single(in)); }

std::string parse_choice(const std::vector<std::string>& in, const std::vector<std::string>& allowed) {
  const std::string& v = single(in);
  if (std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
    throw ConfigError("'" + v + "' is not allowed, " + allowed_choice(allowed));
  }
  return v;
}

std::vector<double> parse_numbers(const std::vector<std::string>& in, const Range& range) {
  if (in.size() > kMaxArrayElements) {
    throw ConfigError("array has " + std::to_string(in.size()) + " elements, at most " +
                      std::to_string(kMaxArrayElements) + " allowed");
  }
  std::vector<double> out;
  out.reserve(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    try {
      const double v = parse_double(in[i]);
      check_range(v, range);
      out.push_back(v);
    } catch (const ConfigError& e) {
      throw ConfigError("element " + std::to_string(i) + ": " + e.what());
    }
  }
  return out;
}

std::vector<std::string> parse_names(const std::vector<std::string>& in, const std::vector<std::string>& allowed) {
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (std::find(allowed.begin(), allowed.end(), in[i]) == allowed.end()) {
      throw ConfigError("element " + std::to_string(i) + " '" + in[i] + "' is not allowed, " + allowed_names(allowed));
    }
    if (std::find(in.begin(), in.begin() + static_cast<std::ptrdiff_t>(i), in[i]) !=
        in.begin() + static_cast<std::ptrdiff_t>(i)) {
      throw ConfigError("element " + std::to_string(i) + " '" + in[i] + "' appears twice");
    }
  }
  return in;
}

std::string show(double v) { return format_double(v); }
std::string show(int64_t v) { return std::to_string(v); }
std::string show(bool v) { return v ? "true" : "false"; }
std::string show(const std::string& v) { return "\"" + v + "\""; }

std::string show(const std::vector<double>& v) {
  std::vector<std::string> parts;
  parts.reserve(v.size());
  for (const double x : v) parts.push_back(format_double(x));
  return "[" + join(parts, ", ") + "]";
}

std::string show(const std::vector<std::string>& v) {
  std::vector<std::string> parts;
  parts.reserve(v.size());
  for (const auto& x : v) parts.push_back("\"" + x + "\"");
  return "[" + join(parts, ", ") + "]";
}

std::string allowed_range(const Range& range, const std::string& unit) { return describe(range, unit); }
std::string allowed_integers(int64_t min, int64_t max) {
  return "integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
}
std::string allowed_choice(const std::vector<std::string>& allowed) { return "one of: " + join(allowed, ", "); }
std::string allowed_numbers(const Range& range, const std::string& unit) {
  return "array of up to " + std::to_string(kMaxArrayElements) + " numbers in " + describe(range, unit);
}
std::string allowed_names(const std::vector<std::string>& allowed) {
  return "array of distinct names from: " + join(allowed, ", ");
}

}  // namespace params

void ParamRegistry::add_entry(ConfigEntry entry) {
  if (index_.count(entry.key) > 0) throw ConfigError("parameter '" + entry.key + "' is defined twice");
  index_[entry.key] = entries_.size();
  entries_.push_back(std::move(entry));
}

const ConfigEntry* ParamRegistry::find(const std::string& key) const {
  const auto it = index_.find(key);
  return it == index_.end() ? nullptr : &entries_[it->second];
}

void ParamRegistry::apply_text(const std::string& text, const std::string& origin) {
  for (const auto& item : toml_reader::parse(text, origin)) {
    const ConfigEntry* entry = find(item.key);
    const std::string where = origin + ":" + std::to_string(item.line) + ": ";
    if (entry == nullptr) {
      const auto dot = item.key.find('.');
      const std::string section = dot == std::string::npos ? std::string{} : item.key.substr(0, dot + 1);
      std::vector<std::string> known;
      for (const auto& e : entries_) {
        if (!section.empty() && e.key.rfind(section, 0) == 0) known.push_back(e.key.substr(section.size()));
      }
      throw ConfigError(
          where + "unknown key '" + item.key + "'" +
          (known.empty() ? std::string(" (unknown section)")
                         : " (known in [" + section.substr(0, section.size() - 1) + "]: " + join(known, ", ") + ")"));
    }
    try {
      check_kind(item, entry->kind);
      entry->assign(item.values);
    } catch (const ConfigError& e) {
      throw ConfigError(where + item.key + ": " + e.what() + " (allowed: " + entry->allowed + ")");
    }
  }
}

void ParamRegistry::apply_file(const std::string& path) {
  // Only a regular file, and only up to kMaxConfigBytes: a directory or /dev/null would give
  // the defaults without a word, /dev/zero would never end.
  const std::string what = "config file '" + path + "'";
  const std::string allowed =
      " (allowed: a regular TOML file of at most " + std::to_string(kMaxConfigBytes >> 20U) + " MiB)";
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    throw ConfigError("cannot read config file '" + path + "': " + std::strerror(errno));
  }
  if (S_ISDIR(st.st_mode)) throw ConfigError(what + " is a directory" + allowed);
  if (!S_ISREG(st.st_mode)) {
    const char* type = S_ISCHR(st.st_mode)    ? "a character device"
                       : S_ISBLK(st.st_mode)  ? "a block device"
                       : S_ISFIFO(st.st_mode) ? "a pipe"
                       : S_ISSOCK(st.st_mode) ? "a socket"
                                              : "not a regular file";
    throw ConfigError(what + " is " + type + allowed);
  }
  if (static_cast<std::size_t>(st.st_size) > kMaxConfigBytes) {
    throw ConfigError(what + " is " + std::to_string(st.st_size) + " bytes" + allowed);
  }
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw ConfigError("cannot read config file '" + path + "': " + std::strerror(errno));
  std::string text;
  char buffer[1U << 14U];
  for (;;) {  // bounded also when stat's size lies (files in /proc report 0)
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      throw ConfigError("cannot read config file '" + path + "': " + std::strerror(e));
    }
    if (n == 0) break;
    text.append(buffer, static_cast<std::size_t>(n));
    if (text.size() > kMaxConfigBytes) {
      ::close(fd);
      std::string message = what;
      message.append(" is over ").append(std::to_string(kMaxConfigBytes)).append(" bytes").append(allowed);
      throw ConfigError(message);
    }
  }
  ::close(fd);
  apply_text(text, path);
}

void ParamRegistry::apply_value(const std::string& key, const std::string& value, const std::string& origin) {
  const ConfigEntry* entry = find(key);
  if (entry == nullptr) throw ConfigError(origin + ": unknown key '" + key + "'");
  const bool is_array = entry->allowed.rfind("array", 0) == 0;
  try {
    entry->assign(is_array ? split_cli_array(value) : std::vector<std::string>{value});
  } catch (const ConfigError& e) {
    throw ConfigError(origin + " " + value + ": " + e.what() + " (allowed: " + entry->allowed + ")");
  }
}

std::string ParamRegistry::to_toml() const {
  // Sections in order of first appearance, each once (TOML forbids a repeated [section]).
  std::vector<std::string> order;
  std::map<std::string, std::string> body;
  for (const auto& e : entries_) {
    const auto dot = e.key.find('.');
    const std::string s = e.key.substr(0, dot);
    if (body.count(s) == 0) order.push_back(s);
    body[s] += e.key.substr(dot + 1) + " = " + e.show() + "\n";
  }
  std::ostringstream out;
  for (std::size_t i = 0; i < order.size(); ++i)
    out << (i > 0 ? "\n" : "") << "[" << order[i] << "]\n" << body[order[i]];
  return out.str();
}

std::string ParamRegistry::reference_markdown() const {
  std::ostringstream out;
  std::string section;
  for (const auto& e : entries_) {
    const std::string s = e.key.substr(0, e.key.find('.'));
    if (s != section) {
      section = s;
      out << "\n## [" << s << "]\n\n" << e.section_title << ".\n\n";
      out << "| key | default | allowed | help |\n|---|---|---|---|\n";
    }
    std::string help = e.help;
    std::string allowed = e.allowed;
    for (auto* text : {&help, &allowed}) {
      for (std::size_t i = 0; (i = text->find('|', i)) != std::string::npos; i += 2) text->replace(i, 1, "\\|");
    }
    out << "| `" << e.key.substr(s.size() + 1) << "` | `" << e.default_value << "` | " << allowed << " | " << help
        << " |\n";
  }
  return out.str();
}

}  // namespace lucid
