// SPDX-License-Identifier: MIT
// libFuzzer target for the LCM log reader (lucid::tools::LogReader) and the schema-driven reader
// over it (DecodedLogReader, what export, metrics, estimate and replay read logs with): any file
// is read to its end without a crash, an out-of-bounds read, another exception or a hang (ASan,
// UBSan, libFuzzer's timeout). The accounting adds up: every byte is in exactly one valid event
// or counted as skipped, events come in file order and inside the file, the copying and the
// zero-copy reader see the same events, and every decoded message has a value per field of its
// type, with the element count its fixed-size fields declare.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>

#include "fuzz_support.hpp"
#include "lucid/common/config_error.hpp"
#include "lucid/tools/decoded_log.hpp"
#include "lucid/tools/lcm_log.hpp"

namespace {

using lucid::fuzz::require;
constexpr std::size_t kEventHeaderBytes = 28;  // sync, number, timestamp, channel and data lengths

void check_framing(const std::string& path, std::size_t size) {
  lucid::tools::LogReader copying(path);
  lucid::tools::LogReader mapped(path);
  mapped.copy_data(false);
  lucid::tools::LogEvent a;
  lucid::tools::LogEvent b;
  std::size_t in_events = 0;
  int64_t last_offset = -1;
  while (copying.next(a)) {
    require(mapped.next(b), "the zero-copy reader sees every event");
    require(a.offset > last_offset, "events come in file order");
    const std::size_t bytes = kEventHeaderBytes + a.channel.size() + a.size;
    require(static_cast<std::size_t>(a.offset) + bytes <= size, "an event lies inside the file");
    require(a.data.size() == a.size && a.bytes == a.data.data(), "a copied event's bytes are its data");
    require(b.offset == a.offset && b.channel == a.channel && b.size == a.size && b.number == a.number &&
                b.timestamp_us == a.timestamp_us && (a.size == 0 || std::memcmp(a.bytes, b.bytes, a.size) == 0),
            "the zero-copy reader sees the same events");
    in_events += bytes;
    last_offset = a.offset;
  }
  require(!mapped.next(b), "the zero-copy reader sees no extra event");
  const lucid::tools::LogDamage d = copying.damage();
  require(d.file_bytes == static_cast<int64_t>(size), "the damage report counts the file's bytes");
  require(static_cast<std::size_t>(d.skipped_bytes) + in_events == size, "every byte is in one valid event or skipped");
  require(d.lost_events >= 0 && d.spots >= 0 && (d.spots > 0) == (d.skipped_bytes > 0),
          "skipped bytes come with a damaged spot");
  require(copying.problems().size() <= 21, "the problem list is bounded");
  require(copying.events() == mapped.events(), "both readers count the same events");
}

void check_decoding(const std::string& path) {
  lucid::tools::DecodedLogReader reader(path, "");
  lucid::tools::DecodedEvent e;
  while (reader.next(e)) {
    require(e.type != nullptr, "a decoded event has a type");
    require(e.message.size() == e.type->fields.size(), "a decoded message has a value per field");
    for (std::size_t f = 0; f < e.message.size(); ++f) {
      const auto& field = e.type->fields[f];
      if (field.fixed_size()) {
        require(e.message[f].size() == field.fixed_elements(), "a fixed-size field has its declared elements");
      }
    }
  }
  (void)reader.problems();
  (void)reader.run_info();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  static lucid::fuzz::InputFile input("log_in");
  const std::string& path = input.write(data, size);
  try {
    (void)lucid::tools::is_lcm_log(path);
  } catch (const lucid::ConfigError&) {
    // "neither an LCM log nor a CSV": allowed; the readers below must still cope.
  }
  check_framing(path, size);
  check_decoding(path);
  return 0;
}
