// SPDX-License-Identifier: MIT
#pragma once
// The run record (run_info_t) that `lucid record` and `lucid replay` write first into a log:
// the effective configuration, source revision, host and this build's type fingerprints.

#include <lucid/run_info_t.hpp>
#include <string>

#include "lucid/common/config.hpp"

namespace lucid::tools {

[[nodiscard]] run_info_t make_run_info(const std::string& tool, const std::string& command_line,
                                       const std::string& lcm_url, const std::string& channel_prefix,
                                       const CliConfig& config);

}  // namespace lucid::tools
