// SPDX-License-Identifier: MIT
// libFuzzer target for the schema reader and decoder (lucid::tools::parse_lcm, decode), what the
// log tools decode every channel by. The input is a .lcm text, a zero byte, then a message: the
// text either parses or is an LcmSchemaError; the message is decoded as each type the text
// declares and as each of lucid's own types, with the type's fingerprint written over its first
// 8 bytes (so the fuzzer reaches the fields). Nothing crashes, reads out of bounds, throws
// anything else or hangs (ASan, UBSan); a message that decodes has a value per field, the
// element count each fixed or variable dimension gives, and values of its field's kind only.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "lucid/tools/lcm_schema.hpp"

namespace {

using lucid::fuzz::require;
using namespace lucid::tools;

std::size_t expected_elements(const LcmStruct& type, const LcmField& field, const LcmMessage& m) {
  std::size_t n = 1;
  for (const auto& d : field.dims) {
    if (!d.variable) {
      n *= static_cast<std::size_t>(d.size);
      continue;
    }
    const int at = type.field_index(d.size_text);
    require(at >= 0, "a variable dimension names a field of its type");
    const auto& size_field = m[static_cast<std::size_t>(at)].integer;
    require(size_field.size() == 1, "a variable dimension names an integer scalar");
    n *= static_cast<std::size_t>(size_field.front());
  }
  return n;
}

void decode_as(const LcmStruct& type, std::vector<uint8_t>& message) {
  if (message.size() >= 8) {
    for (std::size_t i = 0; i < 8; ++i) {
      message[i] = static_cast<uint8_t>(static_cast<uint64_t>(type.fingerprint) >> (56U - 8U * i));
    }
  }
  LcmMessage m;
  std::string error;
  if (!decode(type, message.data(), message.size(), m, error)) {
    require(!error.empty(), "a refused message says why");
    return;
  }
  require(message_fingerprint(message.data(), message.size()) == type.fingerprint, "the fingerprint is checked");
  require(m.size() == type.fields.size(), "a decoded message has a value per field");
  for (std::size_t f = 0; f < m.size(); ++f) {
    const LcmField& field = type.fields[f];
    const LcmFieldValue& v = m[f];
    require(v.size() == expected_elements(type, field, m), "a field has the elements its dimensions give");
    switch (value_kind(field.type)) {
      case LcmValueKind::kReal:
        require(v.integer.empty() && v.text.empty(), "a real field holds reals");
        break;
      case LcmValueKind::kInteger:
        require(v.real.empty() && v.text.empty(), "an integer field holds integers");
        break;
      case LcmValueKind::kText:
        require(v.real.empty() && v.integer.empty(), "a string field holds text");
        break;
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const auto* end = data + size;
  const auto* nul = static_cast<const uint8_t*>(std::memchr(data, 0, size));
  const std::string text(reinterpret_cast<const char*>(data),
                         nul == nullptr ? size : static_cast<std::size_t>(nul - data));
  const std::vector<uint8_t> message(nul == nullptr ? end : nul + 1, end);
  std::vector<LcmStruct> parsed;
  try {
    parsed = parse_lcm(text, "fuzz.lcm");
    LcmTypeRegistry registry;
    for (const auto& t : parsed) registry.add(t);
  } catch (const LcmSchemaError&) {
    parsed.clear();  // refused, with a message: allowed
  }
  std::vector<uint8_t> scratch;
  for (const auto& type : parsed) {
    scratch = message;
    decode_as(type, scratch);
  }
  for (const auto& type : LcmTypeRegistry::embedded().types()) {
    scratch = message;
    decode_as(type, scratch);
  }
  return 0;
}
