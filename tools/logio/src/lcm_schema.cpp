// SPDX-License-Identifier: MIT
#include "lucid/tools/lcm_schema.hpp"

#include <cctype>
#include <cstring>

namespace lucid::tools {

namespace {

// --- lexer -----------------------------------------------------------------------------------

struct Token {
  std::string text;
  int line = 0;
};

std::vector<Token> tokenize(const std::string& s, const std::string& origin) {
  std::vector<Token> out;
  int line = 1;
  std::size_t i = 0;
  while (i < s.size()) {
    const char c = s[i];
    if (c == '\n') {
      ++line;
      ++i;
    } else if (std::isspace(static_cast<unsigned char>(c)) != 0) {
      ++i;
    } else if (c == '/' && i + 1 < s.size() && s[i + 1] == '/') {
      while (i < s.size() && s[i] != '\n') ++i;
    } else if (c == '/' && i + 1 < s.size() && s[i + 1] == '*') {
      const std::size_t end = s.find("*/", i + 2);
      if (end == std::string::npos) throw LcmSchemaError(origin + ":" + std::to_string(line) + ": unclosed comment");
      for (std::size_t j = i; j < end; ++j) line += s[j] == '\n' ? 1 : 0;
      i = end + 2;
    } else if (std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '.' || c == '-' || c == '+') {
      std::size_t j = i;
      while (j < s.size() && (std::isalnum(static_cast<unsigned char>(s[j])) != 0 || s[j] == '_' || s[j] == '.' ||
                              s[j] == '-' || s[j] == '+')) {
        ++j;
      }
      out.push_back({s.substr(i, j - i), line});
      i = j;
    } else {
      out.push_back({std::string(1, c), line});
      ++i;
    }
  }
  return out;
}

const std::map<std::string, LcmPrimitive>& primitives() {
  static const std::map<std::string, LcmPrimitive> p = {
      {"int8_t", LcmPrimitive::kInt8},   {"int16_t", LcmPrimitive::kInt16}, {"int32_t", LcmPrimitive::kInt32},
      {"int64_t", LcmPrimitive::kInt64}, {"byte", LcmPrimitive::kByte},     {"float", LcmPrimitive::kFloat},
      {"double", LcmPrimitive::kDouble}, {"string", LcmPrimitive::kString}, {"boolean", LcmPrimitive::kBoolean}};
  return p;
}

bool is_identifier(const std::string& s) {
  if (s.empty() || (std::isalpha(static_cast<unsigned char>(s[0])) == 0 && s[0] != '_')) return false;
  for (const char c : s) {
    if (std::isalnum(static_cast<unsigned char>(c)) == 0 && c != '_') return false;
  }
  return true;
}

// --- fingerprint, exactly as lcm-gen (lcmgen.c: hash_update, hash_string_update) -----------

int64_t hash_update(int64_t v, char c) {
  const uint64_t shifted = (static_cast<uint64_t>(v) << 8U) ^ static_cast<uint64_t>(v >> 55);
  return static_cast<int64_t>(shifted + static_cast<uint64_t>(static_cast<int64_t>(c)));
}

int64_t hash_string_update(int64_t v, const std::string& s) {
  v = hash_update(v, static_cast<char>(s.size()));
  for (const char c : s) v = hash_update(v, c);
  return v;
}

int64_t struct_fingerprint(const LcmStruct& st) {
  int64_t v = 0x12345678;
  for (const auto& f : st.fields) {
    v = hash_string_update(v, f.name);
    v = hash_string_update(v, f.type_name);  // every member is primitive here
    v = hash_update(v, static_cast<char>(f.dims.size()));
    for (const auto& d : f.dims) {
      v = hash_update(v, static_cast<char>(d.variable ? 1 : 0));  // LCM_CONST = 0, LCM_VAR = 1
      v = hash_string_update(v, d.size_text);
    }
  }
  // The generated getHash(): rotate left by one.
  const auto u = static_cast<uint64_t>(v);
  return static_cast<int64_t>((u << 1U) + ((u >> 63U) & 1U));
}

// --- parser ----------------------------------------------------------------------------------

class Parser {
 public:
  Parser(std::vector<Token> tokens, std::string origin) : t_(std::move(tokens)), origin_(std::move(origin)) {}

  std::vector<LcmStruct> parse() {
    std::vector<LcmStruct> out;
    std::string package;
    while (i_ < t_.size()) {
      const std::string word = take("'package' or 'struct'");
      if (word == "package") {
        package = take("a package name");
        expect(";");
      } else if (word == "struct") {
        out.push_back(parse_struct(package));
      } else {
        fail("expected 'package' or 'struct', found '" + word + "'");
      }
    }
    return out;
  }

 private:
  LcmStruct parse_struct(const std::string& package) {
    LcmStruct st;
    st.package = package;
    st.name = take("a struct name");
    if (!is_identifier(st.name)) fail("'" + st.name + "' is not a struct name");
    expect("{");
    while (peek() != "}") {
      const std::string type = take("a member type or 'const'");
      if (type == "const") {
        skip_const();
        continue;
      }
      const auto prim = primitives().find(type);
      if (prim == primitives().end()) {
        fail("member type '" + type + "' of " + st.name +
             ": only primitive types are supported (nested struct members are not)");
      }
      LcmField f;
      f.type_name = type;
      f.type = prim->second;
      f.name = take("a member name");
      if (!is_identifier(f.name)) fail("'" + f.name + "' is not a member name");
      if (st.field_index(f.name) >= 0) fail("member '" + f.name + "' of " + st.name + " is declared twice");
      while (peek() == "[") {
        expect("[");
        const std::string size = take("an array size");
        LcmDimension d;
        d.size_text = size;
        if (std::isdigit(static_cast<unsigned char>(size[0])) != 0) {
          for (const char ch : size) {
            if (std::isdigit(static_cast<unsigned char>(ch)) == 0) fail("array size '" + size + "' is not a number");
          }
          if (size.size() > 7) fail("array size " + size + " of " + f.name + " is too large");
          d.size = std::stoi(size);
        } else {
          const int idx = st.field_index(size);
          if (idx < 0) fail("array size '" + size + "' of " + f.name + " is not an earlier member");
          const LcmField& sf = st.fields[static_cast<std::size_t>(idx)];
          const LcmPrimitive pt = sf.type;
          if (pt != LcmPrimitive::kInt8 && pt != LcmPrimitive::kInt16 && pt != LcmPrimitive::kInt32 &&
              pt != LcmPrimitive::kInt64) {
            fail("array size '" + size + "' of " + f.name + " is not an integer member");
          }
          if (!sf.dims.empty()) fail("array size '" + size + "' of " + f.name + " is an array, not one integer");
          d.variable = true;
        }
        f.dims.push_back(d);
        expect("]");
      }
      expect(";");
      st.fields.push_back(std::move(f));
    }
    expect("}");
    st.fingerprint = struct_fingerprint(st);
    return st;
  }

  void skip_const() {
    while (take("';' after a constant") != ";") {
    }
  }
  [[nodiscard]] std::string peek() const { return i_ < t_.size() ? t_[i_].text : std::string(); }
  std::string take(const std::string& what) {
    if (i_ >= t_.size()) fail("unexpected end of file, expected " + what);
    return t_[i_++].text;
  }
  void expect(const std::string& s) {
    const std::string got = take("'" + s + "'");
    if (got != s) {
      --i_;
      fail("expected '" + s + "', found '" + got + "'");
    }
  }
  [[noreturn]] void fail(const std::string& why) const {
    const int line = t_.empty() ? 0 : t_[std::min(i_, t_.size() - 1)].line;
    throw LcmSchemaError(origin_ + ":" + std::to_string(line) + ": " + why);
  }

  std::vector<Token> t_;
  std::string origin_;
  std::size_t i_ = 0;
};

// --- decoder ---------------------------------------------------------------------------------

class Cursor {
 public:
  Cursor(const uint8_t* d, std::size_t n) : d_(d), n_(n) {}
  [[nodiscard]] std::size_t left() const { return n_ - pos_; }
  [[nodiscard]] std::size_t pos() const { return pos_; }
  bool read_be(std::size_t bytes, uint64_t& v) {
    if (left() < bytes) return false;
    v = 0;
    for (std::size_t i = 0; i < bytes; ++i) v = (v << 8U) | d_[pos_ + i];
    pos_ += bytes;
    return true;
  }
  bool read_raw(std::size_t bytes, std::string& s) {
    if (left() < bytes) return false;
    s.assign(reinterpret_cast<const char*>(d_ + pos_), bytes);
    pos_ += bytes;
    return true;
  }

 private:
  const uint8_t* d_;
  std::size_t n_;
  std::size_t pos_ = 0;
};

int64_t sign_extend(uint64_t v, std::size_t bytes) {
  if (bytes == 8) return static_cast<int64_t>(v);
  const uint64_t sign = uint64_t{1} << (8 * bytes - 1);
  return static_cast<int64_t>((v ^ sign) - sign);
}

bool read_element(LcmPrimitive p, Cursor& c, LcmFieldValue& out, std::string& error) {
  uint64_t v = 0;
  switch (p) {
    case LcmPrimitive::kInt8:
    case LcmPrimitive::kBoolean:
      if (!c.read_be(1, v)) return false;
      out.integer.push_back(sign_extend(v, 1));
      return true;
    case LcmPrimitive::kByte:
      if (!c.read_be(1, v)) return false;
      out.integer.push_back(static_cast<int64_t>(v));
      return true;
    case LcmPrimitive::kInt16:
      if (!c.read_be(2, v)) return false;
      out.integer.push_back(sign_extend(v, 2));
      return true;
    case LcmPrimitive::kInt32:
      if (!c.read_be(4, v)) return false;
      out.integer.push_back(sign_extend(v, 4));
      return true;
    case LcmPrimitive::kInt64:
      if (!c.read_be(8, v)) return false;
      out.integer.push_back(static_cast<int64_t>(v));
      return true;
    case LcmPrimitive::kFloat: {
      if (!c.read_be(4, v)) return false;
      const auto bits = static_cast<uint32_t>(v);
      float f = 0.0F;
      std::memcpy(&f, &bits, sizeof f);
      out.real.push_back(static_cast<double>(f));
      return true;
    }
    case LcmPrimitive::kDouble: {
      if (!c.read_be(8, v)) return false;
      double d = 0.0;
      std::memcpy(&d, &v, sizeof d);
      out.real.push_back(d);
      return true;
    }
    case LcmPrimitive::kString: {
      if (!c.read_be(4, v)) return false;
      const int64_t len = sign_extend(v, 4);  // includes the terminating NUL
      if (len < 1 || static_cast<std::size_t>(len) > c.left()) {
        error = "string length " + std::to_string(len) + " at byte " + std::to_string(c.pos() - 4) + " exceeds the " +
                std::to_string(c.left()) + " bytes left";
        return false;
      }
      std::string s;
      (void)c.read_raw(static_cast<std::size_t>(len), s);
      if (s.back() != '\0') {
        error = "string at byte " + std::to_string(c.pos() - static_cast<std::size_t>(len)) + " is not terminated";
        return false;
      }
      s.pop_back();
      out.text.push_back(std::move(s));
      return true;
    }
  }
  return false;
}

}  // namespace

LcmValueKind value_kind(LcmPrimitive p) {
  switch (p) {
    case LcmPrimitive::kFloat:
    case LcmPrimitive::kDouble:
      return LcmValueKind::kReal;
    case LcmPrimitive::kString:
      return LcmValueKind::kText;
    default:
      return LcmValueKind::kInteger;
  }
}

bool LcmField::fixed_size() const {
  for (const auto& d : dims) {
    if (d.variable) return false;
  }
  return true;
}

std::size_t LcmField::fixed_elements() const {
  std::size_t n = 1;
  for (const auto& d : dims) n *= d.variable ? 0 : static_cast<std::size_t>(d.size);
  return n;
}

int LcmStruct::field_index(const std::string& field) const {
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (fields[i].name == field) return static_cast<int>(i);
  }
  return -1;
}

double LcmFieldValue::as_double(std::size_t i) const {
  if (i < real.size()) return real[i];
  if (i < integer.size()) return static_cast<double>(integer[i]);
  return 0.0;
}

std::vector<LcmStruct> parse_lcm(const std::string& text, const std::string& origin) {
  return Parser(tokenize(text, origin), origin).parse();
}

int64_t message_fingerprint(const uint8_t* data, std::size_t size) {
  if (size < 8) return 0;
  uint64_t v = 0;
  for (std::size_t i = 0; i < 8; ++i) v = (v << 8U) | data[i];
  return static_cast<int64_t>(v);
}

bool decode(const LcmStruct& type, const uint8_t* data, std::size_t size, LcmMessage& out, std::string& error) {
  if (size < 8) {
    error = "message of " + std::to_string(size) + " bytes is shorter than its 8-byte fingerprint";
    return false;
  }
  const int64_t fp = message_fingerprint(data, size);
  if (fp != type.fingerprint) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "fingerprint 0x%016llx is not %s's 0x%016llx", static_cast<unsigned long long>(fp),
                  type.full_name().c_str(), static_cast<unsigned long long>(type.fingerprint));
    error = buf;
    return false;
  }
  Cursor c(data + 8, size - 8);
  out.assign(type.fields.size(), LcmFieldValue{});
  for (std::size_t fi = 0; fi < type.fields.size(); ++fi) {
    const LcmField& f = type.fields[fi];
    std::size_t count = 1;
    for (const auto& d : f.dims) {
      int64_t n = d.size;
      if (d.variable) {
        const auto& sizes = out[static_cast<std::size_t>(type.field_index(d.size_text))].integer;
        n = sizes.empty() ? -1 : sizes.front();
      }
      if (n < 0 || static_cast<std::size_t>(n) > size) {
        error = "field " + f.name + ": array length " + std::to_string(n) + " (from " + d.size_text +
                ") is impossible in a " + std::to_string(size) + "-byte message";
        return false;
      }
      count *= static_cast<std::size_t>(n);
    }
    for (std::size_t e = 0; e < count; ++e) {
      if (!read_element(f.type, c, out[fi], error)) {
        if (error.empty()) {
          error = "message cut short in field " + f.name + " (" + std::to_string(size) + " bytes)";
        }
        return false;
      }
    }
  }
  if (c.left() != 0) {
    error = std::to_string(c.left()) + " bytes left over after the last field (" + std::to_string(size) + " bytes)";
    return false;
  }
  return true;
}

const LcmTypeRegistry& LcmTypeRegistry::embedded() {
  static const LcmTypeRegistry registry = [] {
    LcmTypeRegistry r;
    for (const auto& src : embedded_lcm_sources()) {
      for (auto& st : parse_lcm(src.text, src.file)) r.add(std::move(st));
    }
    return r;
  }();
  return registry;
}

void LcmTypeRegistry::add(LcmStruct type) {
  for (const auto& t : types_) {
    if (t.fingerprint == type.fingerprint) {
      throw LcmSchemaError(type.full_name() + " and " + t.full_name() +
                           " have the same fingerprint (same members): a log could not tell them apart");
    }
  }
  types_.push_back(std::move(type));
}

const LcmStruct* LcmTypeRegistry::by_fingerprint(int64_t fingerprint) const {
  for (const auto& t : types_) {
    if (t.fingerprint == fingerprint) return &t;
  }
  return nullptr;
}

const LcmStruct* LcmTypeRegistry::by_name(const std::string& name) const {
  for (const auto& t : types_) {
    if (t.full_name() == name || t.name == name) return &t;
  }
  return nullptr;
}

const std::map<std::string, std::string>& lucid_channel_types() {
  static const std::map<std::string, std::string> m = {
      {"SENSOR", "lucid.sensor_sample_t"},
      {"ESTIMATE", "lucid.estimate_t"},
      {"COMMAND", "lucid.actuator_cmd_t"},
      {"SIM_TRUTH", "lucid.sim_truth_t"},
      {"CONTROLLER_STATUS", "lucid.controller_status_t"},
      {"CONTROLLER_REQUEST", "lucid.controller_request_t"},
      {"RUN_INFO", "lucid.run_info_t"},
      {"BRIDGE_STATUS", "lucid.bridge_status_t"},
      {"ESTIMATOR_REQUEST", "lucid.estimator_request_t"},
      {"ESTIMATOR_STATUS", "lucid.estimator_status_t"},
  };
  return m;
}

bool is_command_type(const LcmStruct& type) {
  return type.full_name() == "lucid.actuator_cmd_t" || type.full_name() == "lucid.controller_request_t" ||
         type.full_name() == "lucid.estimator_request_t";
}

}  // namespace lucid::tools
