// SPDX-License-Identifier: MIT
#pragma once
// A reader of LCM type definitions (.lcm) and a decoder driven by them, like lcm-spy's
// reflection: the tools that show every field of every channel (`lucid export`, `lucid
// metrics`, the run record) decode by the schema instead of a hand-kept field list, so a
// field added to a .lcm file appears everywhere without code. The fingerprint is computed as
// lcm-gen computes it (tests compare it with the generated getHash()). The build embeds
// lcmtypes/*.lcm (cmake/EmbedLcm.cmake). Flat structs of primitives and primitive arrays
// (fixed or variable length) are supported; nested struct members are refused with a message.
// Setup-time and tool code: parsing throws LcmSchemaError; decoding returns a message.

#include <cstddef>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace lucid::tools {

class LcmSchemaError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One embedded .lcm file.
struct LcmSource {
  const char* file;
  const char* text;
};
/// lcmtypes/*.lcm as built into this program.
[[nodiscard]] const std::vector<LcmSource>& embedded_lcm_sources();
/// Source revision of this build (git describe --always --dirty), "unknown" outside git.
[[nodiscard]] const char* git_revision();

enum class LcmPrimitive : uint8_t { kInt8, kInt16, kInt32, kInt64, kByte, kFloat, kDouble, kString, kBoolean };

/// Numbers of a field are kept as doubles (float, double) or exact integers (the rest).
enum class LcmValueKind : uint8_t { kReal, kInteger, kText };
[[nodiscard]] LcmValueKind value_kind(LcmPrimitive p);

struct LcmDimension {
  bool variable = false;  ///< size given by an earlier integer field
  int32_t size = 0;       ///< fixed size
  std::string size_text;  ///< as written: the number, or (variable) the field that holds the size
};

struct LcmField {
  std::string name;
  std::string type_name;  ///< as written: "double", "int64_t", ...
  LcmPrimitive type = LcmPrimitive::kDouble;
  std::vector<LcmDimension> dims;
  [[nodiscard]] bool fixed_size() const;
  /// Elements of a fixed-size field (1 for a scalar).
  [[nodiscard]] std::size_t fixed_elements() const;
};

struct LcmStruct {
  std::string package;
  std::string name;
  std::vector<LcmField> fields;
  int64_t fingerprint = 0;  ///< as in the first 8 bytes of an encoded message
  [[nodiscard]] std::string full_name() const { return package.empty() ? name : package + "." + name; }
  [[nodiscard]] int field_index(const std::string& field) const;  ///< -1 if absent
};

/// Parses the structs of one .lcm text; `origin` (a file name) prefixes error messages with
/// the line number.
[[nodiscard]] std::vector<LcmStruct> parse_lcm(const std::string& text, const std::string& origin);

/// One field of one decoded message: the elements (row-major for multi-dimensional arrays) in
/// the vector its value_kind() names.
struct LcmFieldValue {
  std::vector<double> real;
  std::vector<int64_t> integer;
  std::vector<std::string> text;
  [[nodiscard]] double as_double(std::size_t i = 0) const;
  [[nodiscard]] std::size_t size() const { return real.size() + integer.size() + text.size(); }
};
using LcmMessage = std::vector<LcmFieldValue>;  ///< aligned with LcmStruct::fields

/// Decodes `data` as `type`. On failure returns false and says why in `error` (wrong
/// fingerprint, message cut short, implausible array length, bytes left over).
[[nodiscard]] bool decode(const LcmStruct& type, const uint8_t* data, std::size_t size, LcmMessage& out,
                          std::string& error);

/// The fingerprint at the start of an encoded message (0 if shorter than 8 bytes).
[[nodiscard]] int64_t message_fingerprint(const uint8_t* data, std::size_t size);

/// Known types, looked up by fingerprint or name.
class LcmTypeRegistry {
 public:
  /// The types embedded in this build (lcmtypes/*.lcm).
  static const LcmTypeRegistry& embedded();
  void add(LcmStruct type);
  [[nodiscard]] const LcmStruct* by_fingerprint(int64_t fingerprint) const;
  /// Full ("lucid.estimate_t") or short ("estimate_t") name.
  [[nodiscard]] const LcmStruct* by_name(const std::string& name) const;
  [[nodiscard]] const std::vector<LcmStruct>& types() const { return types_; }

 private:
  std::vector<LcmStruct> types_;
};

/// The type each lucid channel carries (without prefix): SENSOR -> sensor_sample_t, ...
[[nodiscard]] const std::map<std::string, std::string>& lucid_channel_types();

/// Channels whose messages move the robot or change what drives it (actuator_cmd_t,
/// controller_request_t and estimator_request_t, found by fingerprint so renamed channels count too).
[[nodiscard]] bool is_command_type(const LcmStruct& type);

}  // namespace lucid::tools
