// SPDX-License-Identifier: MIT
// Host implementation of the check program's platform layer.
#include <cstdio>

#include "platform.hpp"

namespace fw {
void write(const char* text) { std::fputs(text, stdout); }
void counter_start() {}
uint32_t counter_read() { return 0; }
bool counter_available() { return false; }
}  // namespace fw
