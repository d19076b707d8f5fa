// SPDX-License-Identifier: MIT
#pragma once
// Parameter tables: each package owns the table of its section(s), one row per key of
// {key, field, default, range, unit, help}, as libfranka and PX4 keep a parameter's facts in
// one place. The struct's defaults, the TOML reader's checks, `--section.key` and its --help,
// and docs/parameters.md all come from the rows. Setup-time only: this header allocates and
// throws lucid::ConfigError, never on a hot path.
//
//   const ParamTable<RobotParams>& robot_table() {
//     static const ParamTable<RobotParams> table("robot", "Robot-side cart", {
//         number("mass_kg", &RobotParams::mass_kg, 16.0, {0.01, 1000}, "kg", "robot mass m_r"),
//     });
//     return table;
//   }

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "lucid/common/config_error.hpp"

namespace lucid {

/// A config file is read only up to this size (1 MiB; bench.toml is a few KiB).
constexpr std::size_t kMaxConfigBytes = std::size_t{1} << 20U;

/// The TOML type a key takes: a file that writes another (mass_kg = "3", mass_kg = [3.0],
/// model = 3) is an error naming file:line, key, value and this type.
enum class ConfigKind { kNumber, kInteger, kBoolean, kString, kNumberArray, kStringArray };

/// "a number", "an array of \"strings\"", ... (for error messages).
[[nodiscard]] std::string describe(ConfigKind kind);

/// An allowed interval of a number: [min, max], or (min, max] when min_open.
struct Range {
  double min;
  double max;
  bool min_open = false;
};

/// The parsing, checking and printing behind the rows (one value as text in, a checked value
/// out; ConfigError without the key, which the caller adds).
namespace params {
[[nodiscard]] double parse_number(const std::vector<std::string>& inputs, const Range& range);
[[nodiscard]] int64_t parse_integer(const std::vector<std::string>& inputs, int64_t min, int64_t max);
[[nodiscard]] bool parse_flag(const std::vector<std::string>& inputs);
[[nodiscard]] std::string parse_choice(const std::vector<std::string>& inputs, const std::vector<std::string>& allowed);
[[nodiscard]] std::vector<double> parse_numbers(const std::vector<std::string>& inputs, const Range& range);
[[nodiscard]] std::vector<std::string> parse_names(const std::vector<std::string>& inputs,
                                                   const std::vector<std::string>& allowed);
[[nodiscard]] std::string show(double v);
[[nodiscard]] std::string show(int64_t v);
[[nodiscard]] std::string show(bool v);
[[nodiscard]] std::string show(const std::string& v);
[[nodiscard]] std::string show(const std::vector<double>& v);
[[nodiscard]] std::string show(const std::vector<std::string>& v);
[[nodiscard]] std::string allowed_range(const Range& range, const std::string& unit);
[[nodiscard]] std::string allowed_integers(int64_t min, int64_t max);
[[nodiscard]] std::string allowed_choice(const std::vector<std::string>& allowed);
[[nodiscard]] std::string allowed_numbers(const Range& range, const std::string& unit);
[[nodiscard]] std::string allowed_names(const std::vector<std::string>& allowed);
/// At most this many elements in a number array.
constexpr std::size_t kMaxArrayElements = 16;
}  // namespace params

/// One row of a section's table, over the section's struct S.
template <class S>
struct ParamRow {
  std::string key;   ///< within the section, e.g. "mass_kg"
  std::string unit;  ///< e.g. "kg", "" for none
  std::string help;
  std::string allowed;  ///< human-readable allowed range or set, for messages and docs
  ConfigKind kind = ConfigKind::kNumber;
  std::function<void(S&, const std::vector<std::string>&)> assign;  ///< parse, check, store (throws)
  std::function<std::string(const S&)> show;                        ///< the value as TOML text
  std::function<void(S&)> set_default;
};

/// A row of field type T: `parse` turns the inputs into a checked T (throws ConfigError).
template <class S, class T, class Parse>
ParamRow<S> make_row(std::string key, T S::*field, T fallback, std::string unit, std::string help, std::string allowed,
                     ConfigKind kind, Parse parse) {
  return {std::move(key),
          std::move(unit),
          std::move(help),
          std::move(allowed),
          kind,
          [field, parse](S& s, const std::vector<std::string>& in) { s.*field = parse(in); },
          [field](const S& s) { return params::show(s.*field); },
          [field, value = std::move(fallback)](S& s) { s.*field = value; }};
}

template <class S>
ParamRow<S> number(std::string key, double S::*field, double fallback, Range range, const std::string& unit,
                   std::string help) {
  return make_row<S, double>(std::move(key), field, fallback, unit, std::move(help), params::allowed_range(range, unit),
                             ConfigKind::kNumber,
                             [range](const std::vector<std::string>& in) { return params::parse_number(in, range); });
}

template <class S>
ParamRow<S> integer(std::string key, int64_t S::*field, int64_t fallback, int64_t min, int64_t max, std::string help) {
  return make_row<S, int64_t>(
      std::move(key), field, fallback, "", std::move(help), params::allowed_integers(min, max), ConfigKind::kInteger,
      [min, max](const std::vector<std::string>& in) { return params::parse_integer(in, min, max); });
}

template <class S>
ParamRow<S> flag(std::string key, bool S::*field, bool fallback, std::string help) {
  return make_row<S, bool>(std::move(key), field, fallback, "", std::move(help), "true or false", ConfigKind::kBoolean,
                           [](const std::vector<std::string>& in) { return params::parse_flag(in); });
}

template <class S>
ParamRow<S> choice(std::string key, std::string S::*field, std::string fallback, std::vector<std::string> allowed,
                   std::string help) {
  std::string text = params::allowed_choice(allowed);
  return make_row<S, std::string>(
      std::move(key), field, std::move(fallback), "", std::move(help), std::move(text), ConfigKind::kString,
      [allowed = std::move(allowed)](const std::vector<std::string>& in) { return params::parse_choice(in, allowed); });
}

template <class S>
ParamRow<S> numbers(std::string key, std::vector<double> S::*field, std::vector<double> fallback, Range range,
                    const std::string& unit, std::string help) {
  return make_row<S, std::vector<double>>(
      std::move(key), field, std::move(fallback), unit, std::move(help), params::allowed_numbers(range, unit),
      ConfigKind::kNumberArray,
      [range](const std::vector<std::string>& in) { return params::parse_numbers(in, range); });
}

template <class S>
ParamRow<S> names(std::string key, std::vector<std::string> S::*field, std::vector<std::string> fallback,
                  std::vector<std::string> allowed, std::string help) {
  std::string text = params::allowed_names(allowed);
  return make_row<S, std::vector<std::string>>(
      std::move(key), field, std::move(fallback), "", std::move(help), std::move(text), ConfigKind::kStringArray,
      [allowed = std::move(allowed)](const std::vector<std::string>& in) { return params::parse_names(in, allowed); });
}

/// One configurable value bound to an instance: what the reader, the command line and the
/// documentation use.
struct ConfigEntry {
  std::string key;   ///< "section.name"
  std::string unit;  ///< e.g. "kg", "" for none
  std::string help;
  std::string allowed;  ///< human-readable allowed range or set, for error messages
  /// Parses `inputs` (one string for scalars, one per element for arrays), checks and stores.
  /// Throws ConfigError with a message that does not yet name the key (the caller adds it).
  std::function<void(const std::vector<std::string>& inputs)> assign;
  std::function<std::string()> show;  ///< current value as TOML text
  ConfigKind kind = ConfigKind::kNumber;
  std::string default_value;  ///< the table's default as TOML text
  std::string section_title;  ///< what the section describes
};

/// A section's table: its rows and the checks that span several of its keys.
template <class S>
class ParamTable {
 public:
  ParamTable(std::string section, std::string title, std::vector<ParamRow<S>> rows,
             std::function<void(const S&)> check = {})
      : section_(std::move(section)), title_(std::move(title)), rows_(std::move(rows)), check_(std::move(check)) {}
  /// Bound entries point at the rows: a table lives as long as its bindings (a function-local
  /// static, as every package's), so it is neither copied nor moved.
  ParamTable(const ParamTable&) = delete;
  ParamTable& operator=(const ParamTable&) = delete;

  [[nodiscard]] const std::string& section() const { return section_; }
  [[nodiscard]] const std::string& title() const { return title_; }
  [[nodiscard]] const std::vector<ParamRow<S>>& rows() const { return rows_; }

  void set_defaults(S& s) const {
    for (const auto& r : rows_) r.set_default(s);
  }
  /// The section's own cross-key checks (e.g. arrays of one length). Throws ConfigError.
  void check(const S& s) const {
    if (check_) check_(s);
  }
  /// Every row bound to `s`, keyed "section.key", appended to `out`.
  void bind(S& s, std::vector<ConfigEntry>& out) const {
    const S defaults;  // S's constructor applies this table's defaults
    for (const auto& r : rows_) {
      S* const target = &s;
      const ParamRow<S>* const row = &r;  // the table is static: rows outlive every binding
      out.push_back({section_ + "." + r.key, r.unit, r.help, r.allowed,
                     [target, row](const std::vector<std::string>& in) { row->assign(*target, in); },
                     [target, row] { return row->show(*target); }, r.kind, r.show(defaults), title_});
    }
  }

 private:
  std::string section_;
  std::string title_;
  std::vector<ParamRow<S>> rows_;
  std::function<void(const S&)> check_;
};

/// Every key of a set of bound sections: the strict TOML reader, `--section.key` values and
/// the configuration as TOML. Not copyable (its entries point into the bound instance).
class ParamRegistry {
 public:
  ParamRegistry() = default;
  ParamRegistry(const ParamRegistry&) = delete;
  ParamRegistry& operator=(const ParamRegistry&) = delete;

  /// Binds a section's table to its instance.
  template <class S>
  void add(const ParamTable<S>& table, S& section) {
    std::vector<ConfigEntry> bound;
    table.bind(section, bound);
    for (auto& e : bound) add_entry(std::move(e));
  }

  [[nodiscard]] const std::vector<ConfigEntry>& entries() const { return entries_; }
  [[nodiscard]] const ConfigEntry* find(const std::string& key) const;

  /// Applies one TOML file. Unknown keys and bad values throw ConfigError naming file and key;
  /// so does a path that is not a readable regular file (a directory, /dev/null, /dev/zero,
  /// /proc/self/mem) or a file over kMaxConfigBytes.
  void apply_file(const std::string& path);
  /// Applies TOML text (for tests); `origin` names it in error messages.
  void apply_text(const std::string& text, const std::string& origin);
  /// Sets one key from a command-line string (array: "1,2,3" or "[1, 2, 3]").
  void apply_value(const std::string& key, const std::string& value, const std::string& origin);

  /// Every bound key as TOML, sections in the order they were added.
  [[nodiscard]] std::string to_toml() const;
  /// The reference of every key (Markdown): per section its title, then per key its default,
  /// its allowed values (with the unit) and its help.
  [[nodiscard]] std::string reference_markdown() const;

 private:
  void add_entry(ConfigEntry entry);
  std::vector<ConfigEntry> entries_;
  std::map<std::string, std::size_t> index_;
};

}  // namespace lucid
