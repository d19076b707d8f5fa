// SPDX-License-Identifier: MIT
// ARM semihosting (bkpt 0xAB) for output and exit under QEMU; the check program's platform
// layer on the target.
#include <cstdint>

#include "platform.hpp"

namespace {
int semihost(int op, const void* arg) {
  register int r0 asm("r0") = op;
  register const void* r1 asm("r1") = arg;
  asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}
}  // namespace

extern "C" void semihost_exit(int code) {
  // SYS_EXIT_EXTENDED (0x20) with ADP_Stopped_ApplicationExit: QEMU exits with `code`.
  const uint32_t block[2] = {0x20026U, static_cast<uint32_t>(code)};
  semihost(0x20, block);
  for (;;) {
  }
}

namespace fw {

void write(const char* text) { semihost(0x04, text); }  // SYS_WRITE0

// SysTick counts the CPU clock: QEMU 7.2's netduinoplus2 runs it at 168 MHz of virtual time,
// and -icount shift=0 makes one instruction 1 ns, so a count is 1000/168 instructions (the check
// calibrates this on a loop of known length).
void counter_start() {
  volatile uint32_t* const syst = reinterpret_cast<volatile uint32_t*>(0xE000E010);
  syst[1] = 0x00FFFFFFU;  // LOAD
  syst[2] = 0U;           // VAL
  syst[0] = 0x5U;         // CTRL: enable, processor clock, no interrupt
}
uint32_t counter_read() {
  volatile uint32_t* const syst = reinterpret_cast<volatile uint32_t*>(0xE000E010);
  return 0x00FFFFFFU - (syst[2] & 0x00FFFFFFU);  // counts down from LOAD
}
bool counter_available() { return true; }

}  // namespace fw
