// SPDX-License-Identifier: MIT
#include "lucid/tools/log_replay.hpp"

#include <chrono>
#include <filesystem>

#include "lucid/tools/run_info.hpp"

namespace lucid::tools {

std::string replay_output_path(const std::string& input, const std::string& output, const std::string& suffix) {
  const std::filesystem::path in(input);
  std::string path = output.empty() ? (in.parent_path() / (in.stem().string() + suffix)).string() : output;
  std::error_code ec;
  if (std::filesystem::equivalent(path, input, ec)) {
    throw ConfigError("replay: the output '" + path + "' is the input (allowed: another file)");
  }
  return path;
}

ReplayConfigSource replay_config_source(const std::string& input, const std::string& prefix, bool ignore_recorded,
                                        bool allow_damaged) {
  ReplayConfigSource s;
  if (ignore_recorded) return s;
  if (recorded_run_info(input, prefix, s.record, s.notes)) {
    s.base = ReplayConfigSource::Base::kRecorded;
  } else if (!s.notes.empty() && !allow_damaged) {
    s.base = ReplayConfigSource::Base::kRefused;
    s.notes.emplace_back(
        "the run record is damaged: not replaying with another configuration (--ignore-recorded-config or "
        "--allow-damaged replay with the config files)");
  } else if (!s.notes.empty()) {
    s.notes.emplace_back("the run record is damaged: replaying with the config files (--allow-damaged)");
  }
  return s;
}

LogReplayRun replay_log_file(const std::string& input, LogReplayer& replayer, LogWriter* writer,
                             Republisher* republisher, const run_info_t& info, const std::string& info_channel,
                             const std::function<bool()>& stop) {
  EventSink sink;
  if (writer != nullptr || republisher != nullptr) {
    sink = [writer, republisher](int64_t ts, const std::string& channel, const uint8_t* data, std::size_t size) {
      if (writer != nullptr) writer->write(ts, channel, data, size);
      if (republisher != nullptr) republisher->publish(ts, channel, data, size);
    };
  }
  LogReader reader(input);
  reader.copy_data(false);  // events are used before the next read: no copies
  LogEvent ev;
  bool wrote_info = false;
  const auto start = std::chrono::steady_clock::now();
  while (reader.next(ev) && !(stop && stop())) {
    replayer.process(ev, sink);
    if (!wrote_info && writer != nullptr) {  // right after the original record (or the first event)
      writer->write_message(ev.timestamp_us, info_channel, info);
      wrote_info = true;
    }
  }
  LogReplayRun run;
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (writer != nullptr) writer->close();
  run.problems = reader.problems();
  run.damage = reader.damage();
  return run;
}

}  // namespace lucid::tools
