// SPDX-License-Identifier: MIT
#include "lucid/tools/run_info.hpp"

#include <unistd.h>

#include "lucid/common/bus.hpp"
#include "lucid/tools/lcm_log.hpp"
#include "lucid/tools/lcm_schema.hpp"

namespace lucid::tools {

run_info_t make_run_info(const std::string& tool, const std::string& command_line, const std::string& lcm_url,
                         const std::string& channel_prefix, const CliConfig& config) {
  run_info_t info{};
  info.utime = wall_utime();
  info.tool = tool + " " + LUCID_VERSION;
  info.git_revision = git_revision();
  char host[256] = {0};
  if (gethostname(host, sizeof host - 1) == 0) info.host = host;
  info.command_line = command_line;
  info.lcm_url = lcm_url;
  info.channel_prefix = channel_prefix;
  for (const auto& f : config.files_used()) info.config_files += (info.config_files.empty() ? "" : ";") + f;
  info.config_toml = config.schema().to_toml();
  for (const auto& t : LcmTypeRegistry::embedded().types()) {
    info.type_names.push_back(t.full_name());
    info.type_fingerprints.push_back(t.fingerprint);
  }
  info.num_types = static_cast<int32_t>(info.type_names.size());
  return info;
}

bool decode_run_info(const uint8_t* data, std::size_t size, run_info_t& out, std::string& error) {
  const LcmStruct* type = LcmTypeRegistry::embedded().by_name("lucid.run_info_t");
  LcmMessage checked;
  if (type == nullptr || !decode(*type, data, size, checked, error)) {
    if (type == nullptr) error = "this build has no lucid.run_info_t schema";
    return false;
  }
  try {
    if (out.decode(data, 0, static_cast<int>(size)) < 0) {
      error = "lcm-gen's decoder refuses it";
      return false;
    }
  } catch (const std::exception& e) {
    error = std::string("lcm-gen's decoder failed: ") + e.what();
    return false;
  }
  return true;
}

bool recorded_run_info(const std::string& path, const std::string& prefix, run_info_t& info,
                       std::vector<std::string>& damaged) {
  constexpr int kSearchedEvents = 16;
  LogReader r(path);
  LogEvent ev;
  for (int i = 0; i < kSearchedEvents && r.next(ev); ++i) {
    if (ev.channel != prefix + "RUN_INFO") continue;
    std::string error;
    if (decode_run_info(ev.data.data(), ev.data.size(), info, error)) return true;
    damaged.push_back("RUN_INFO at event " + std::to_string(ev.number) + " (byte " + std::to_string(ev.offset) +
                      ") is damaged: " + error);
  }
  return false;
}

int run_info_events(const std::string& path) {
  const std::string suffix = "RUN_INFO";
  LogReader r(path);
  LogEvent ev;
  int n = 0;
  while (r.next(ev)) {
    n += ev.channel.size() >= suffix.size() &&
         ev.channel.compare(ev.channel.size() - suffix.size(), suffix.size(), suffix) == 0;
  }
  return n;
}

}  // namespace lucid::tools
