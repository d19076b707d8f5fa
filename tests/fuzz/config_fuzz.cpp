// SPDX-License-Identifier: MIT
// libFuzzer target for the config loader (toml++ through lucid::toml_reader, the ConfigSchema
// and validate()): any TOML text either configures a process set or is a ConfigError, never a
// crash, another exception or undefined behaviour (ASan, UBSan). A configuration that is accepted
// survives its own to_toml(): read into a fresh configuration, it is accepted again and writes
// the same text.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_support.hpp"
#include "lucid/common/config_error.hpp"
#include "lucid/config/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  // The schemas hold no state but their binding to one configuration: built once, and the
  // configurations reset to the defaults for every input.
  static lucid::SystemConfig config;
  static lucid::ConfigSchema schema(config);
  static lucid::SystemConfig again;
  static lucid::ConfigSchema again_schema(again);
  config = lucid::SystemConfig{};
  again = lucid::SystemConfig{};
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    schema.apply_text(text, "fuzz.toml");
    lucid::validate(config);
  } catch (const lucid::ConfigError&) {
    return 0;  // refused, with a message: allowed
  }
  const std::string written = schema.to_toml();
  try {
    again_schema.apply_text(written, "written.toml");
    lucid::validate(again);
  } catch (const lucid::ConfigError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    lucid::fuzz::require(false, "an accepted configuration's to_toml() is accepted");
  }
  lucid::fuzz::require(again_schema.to_toml() == written, "to_toml() of an accepted configuration round-trips");
  return 0;
}
