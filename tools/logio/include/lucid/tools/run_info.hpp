// SPDX-License-Identifier: MIT
#pragma once
// The run record (run_info_t) that `lucid record` and `lucid replay` write first into a log:
// the effective configuration, source revision, host and this build's type fingerprints.

#include <lucid/run_info_t.hpp>
#include <string>
#include <vector>

#include "lucid/config/config.hpp"

namespace lucid::tools {

[[nodiscard]] run_info_t make_run_info(const std::string& tool, const std::string& command_line,
                                       const std::string& lcm_url, const std::string& channel_prefix,
                                       const CliConfig& config);

/// Decodes a RUN_INFO message defensively: the bytes are checked against the schema first
/// (string and array lengths inside the message, strings terminated), so a damaged record
/// gives false and `error` ("string length -3 at byte 40 exceeds ...") instead of
/// lcm-gen's exceptions (std::bad_alloc, basic_string::_M_replace) or a garbage record.
[[nodiscard]] bool decode_run_info(const uint8_t* data, std::size_t size, run_info_t& out, std::string& error);

/// The run record of a log, if one of its first 16 events holds one (`prefix`: the run's channel
/// prefix). A damaged record is skipped for a later intact copy (lucid record logs it more than
/// once); `damaged` receives a line per damaged one.
[[nodiscard]] bool recorded_run_info(const std::string& path, const std::string& prefix, run_info_t& info,
                                     std::vector<std::string>& damaged);

/// Events on a RUN_INFO channel (any prefix) in the log so far.
[[nodiscard]] int run_info_events(const std::string& path);

}  // namespace lucid::tools
