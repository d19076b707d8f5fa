// SPDX-License-Identifier: MIT
#pragma once
// The check program's only dependencies on where it runs: text output and a cycle counter.
#include <cstdint>

namespace fw {
void write(const char* text);
void counter_start();
uint32_t counter_read();  ///< cycles since counter_start (24 bits on the target)
bool counter_available();
}  // namespace fw
