// SPDX-License-Identifier: MIT
#pragma once
// Reads an LCM log and decodes every event by the schema of its type. The type of a channel
// comes from its name (SENSOR -> sensor_sample_t, ..., after the channel prefix) or, for other
// channels, from the message fingerprint (REPLAY_ESTIMATE is an estimate_t). Damage never stops
// the reading; every problem is reported with its event number and byte offset:
//  - a known channel whose fingerprint is another type's (recorded with other types): skipped;
//  - a channel whose fingerprint matches no lucid type: counted, reported once per channel;
//  - a message that does not decode (cut, bytes left over): skipped; a damaged RUN_INFO is
//    reported as "RUN_INFO at event N is damaged: ..." and not used as the run record;
//  - a run_info_t that lists different fingerprints than this build: reported once per type;
//  - damaged framing (bad sync words, a cut last event): reported by LogReader.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "lucid/tools/lcm_log.hpp"
#include "lucid/tools/lcm_schema.hpp"

namespace lucid::tools {

struct DecodedEvent {
  LogEvent event;
  std::string base_channel;  ///< channel without the prefix ("" when the prefix does not match)
  const LcmStruct* type = nullptr;
  LcmMessage message;
};

struct ChannelSummary {
  std::string type;  ///< full type name, or "" when unknown
  int64_t events = 0;
  int64_t decoded = 0;
  int64_t skipped = 0;
};

class DecodedLogReader {
 public:
  /// Throws std::runtime_error naming the path if it cannot be opened.
  explicit DecodedLogReader(const std::string& path, std::string prefix = "",
                            const LcmTypeRegistry& registry = LcmTypeRegistry::embedded());

  /// The next event that decodes; false at the end of the log.
  bool next(DecodedEvent& out);

  /// Every problem so far (LogReader's framing problems first), each with its position.
  [[nodiscard]] std::vector<std::string> problems() const;
  [[nodiscard]] const std::map<std::string, ChannelSummary>& channels() const { return channels_; }
  [[nodiscard]] int64_t events() const { return reader_.events(); }
  /// What the framing damage skipped (LogReader::damage()).
  [[nodiscard]] LogDamage damage() const { return reader_.damage(); }
  /// The log's run record (RUN_INFO), if one was read so far.
  [[nodiscard]] const LcmMessage* run_info() const { return has_run_info_ ? &run_info_ : nullptr; }

 private:
  void note(const std::string& channel, const std::string& what);
  void check_run_info(const LcmStruct& type, const LcmMessage& m);

  LogReader reader_;
  std::string path_;
  std::string prefix_;
  const LcmTypeRegistry& registry_;
  std::map<std::string, ChannelSummary> channels_;
  std::map<std::string, int> noted_;  ///< problems reported per channel (capped)
  std::map<std::string, std::string> unknown_;
  std::vector<std::string> problems_;
  LcmMessage run_info_;
  bool has_run_info_ = false;
};

/// Reads a field of a decoded message by name (NaN when absent): a convenience for tools.
[[nodiscard]] double field_value(const DecodedEvent& e, const std::string& field, std::size_t element = 0);

}  // namespace lucid::tools
