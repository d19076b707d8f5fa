// SPDX-License-Identifier: MIT
#pragma once
// The one exception type of a bad option, file or value (setup time only).

#include <stdexcept>

namespace lucid {

/// Thrown at process setup for any bad option, file or value; run_process prints it and
/// exits 2. I/O failures are lucid::IoError (file_io.hpp), not this.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace lucid
