// SPDX-License-Identifier: MIT
#include "lucid/tools/run_info.hpp"

#include <unistd.h>

#include "lucid/common/bus.hpp"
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

}  // namespace lucid::tools
