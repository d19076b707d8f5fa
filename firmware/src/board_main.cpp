// SPDX-License-Identifier: MIT
// The interface board's firmware for the STM32F405: clocks, the link's USART with interrupt-driven
// receive and transmit rings, and a 5 kHz SysTick interrupt that runs the board loop
// (lucid::board::BoardRunner: link in -> inputs -> estimator -> supervisor and control law ->
// actuator -> TELEMETRY). One source, two Io seams chosen at build time:
//   LUCID_FW_IO_PIL    processor in the loop (pil_io.hpp): the sensors come as PIL_SENSOR frames,
//                      the force goes out in TELEMETRY; lockstep with the host's samples.
//   LUCID_FW_IO_BENCH  the bench drivers (bench_io.hpp): encoders, load-cell ADC, IMUs, DAC.
// No heap (the link fails on any allocator reference), no exceptions, nothing in an interrupt
// waits without a bound. docs/firmware.md has the memory map, the priorities and what QEMU models.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <new>

#include "lucid/board/board_runner.hpp"
#include "stm32f405.hpp"

#if defined(LUCID_FW_IO_PIL)
#include "lucid/board/pil_io.hpp"
#elif defined(LUCID_FW_IO_BENCH)
#include "bench_io.hpp"
#else
#error "define LUCID_FW_IO_PIL or LUCID_FW_IO_BENCH"
#endif

extern "C" void semihost_exit(int code);

namespace {

namespace reg = fw::reg;
namespace board = lucid::board;

constexpr uint32_t kLoopRateHz = 5000;
constexpr uint32_t kPeriodUs = 1000000U / kLoopRateHz;
constexpr uint32_t kCpuHz = 168000000;
constexpr uint32_t kCyclesPerPeriod = kCpuHz / kLoopRateHz;  // 33 600
constexpr uint32_t kApb2Hz = 84000000;
constexpr uint32_t kLinkBaud = 2000000;  // lucid-hw-bridge --baud's default
/// The loop's timer is SysTick (the core's own, on the CPU clock, 168 MHz on silicon and in QEMU's
/// virtual time): QEMU 7.2's model of the STM32's TIM2 does not keep a periodic rate (measured
/// 333 Hz for a 5 kHz setting). Under QEMU -icount shift=0 an instruction takes 1 ns, so a
/// SysTick count is 1000/168 instructions: STATUS reports instructions there.
constexpr uint32_t kInstructionsPer168Counts = 1000;

#if defined(LUCID_FW_IO_PIL)
constexpr uint32_t kFirmwareBuild = 0x1F500001U;  // 0x1F5: PIL image; low bits: its revision
#else
constexpr uint32_t kFirmwareBuild = 0x1F510001U;  // 0x1F51: bench image
#endif

bool g_emulated = false;  // no RCC: QEMU (every RCC register reads 0; on silicon HSION is set)
uint8_t g_cycle_source = 0;
uint32_t g_systick_load = kCyclesPerPeriod - 1U;

/// Cycles since the current period began: DWT CYCCNT on silicon (free running: differences are
/// exact); under QEMU (no DWT) instructions from the loop's SysTick, which restarts every period
/// (exact to 6 instructions unless a tick overruns the period, which then reads short).
uint32_t g_periods = 0;  // SysTick periods begun (its handler counts them)

uint32_t read_cycles() {
  if (g_cycle_source == 1) return reg::at(reg::kDwtCyccnt);
  // The count since the period began, and whether SysTick has wrapped again meanwhile (its
  // exception pends: ICSR.PENDSTSET); re-read when it wrapped between the two reads.
  volatile uint32_t& icsr = reg::at(0xE000ED04U);
  constexpr uint32_t kPendSt = 1U << 26;
  const uint32_t pend_before = icsr & kPendSt;
  uint32_t val = reg::at(reg::kSysTickVal) & 0x00FFFFFFU;
  const uint32_t pend_after = icsr & kPendSt;
  if (pend_before != pend_after) val = reg::at(reg::kSysTickVal) & 0x00FFFFFFU;
  const uint32_t periods = g_periods + (pend_after != 0U ? 1U : 0U);
  // One period is 33 600 counts = 200 000 instructions exactly: the sum wraps consistently.
  return periods * (kCyclesPerPeriod * kInstructionsPer168Counts / 168U) +
         (g_systick_load - val) * kInstructionsPer168Counts / 168U;
}

void cycles_init() {
  reg::at(reg::kDemcr) |= reg::kDemcrTrcena;
  reg::at(reg::kDwtCyccnt) = 0;
  reg::at(reg::kDwtCtrl) |= 1U;  // CYCCNTENA
  const uint32_t a = reg::at(reg::kDwtCyccnt);
  for (volatile int i = 0; i < 10; ++i) {
  }
  g_cycle_source = reg::at(reg::kDwtCyccnt) != a ? 1 : 2;
}

/// 168 MHz from an 8 MHz HSE (PLL M 8, N 336, P 2, Q 7), APB1 42 MHz, APB2 84 MHz, 5 flash wait
/// states. Every wait is bounded. False: the crystal or the PLL did not come up.
bool clock_init() {
  if (reg::at(reg::kRccCr) == 0U) {
    g_emulated = true;  // QEMU: no clock tree to set up
    return true;
  }
  reg::at(reg::kFlashAcr) = 5U | (1U << 8) | (1U << 9) | (1U << 10);  // LATENCY 5, PRFTEN, ICEN, DCEN
  reg::at(reg::kRccCr) |= reg::kCrHseon;
  int wait = 0;
  while ((reg::at(reg::kRccCr) & reg::kCrHserdy) == 0U) {
    if (++wait > 500000) return false;
  }
  reg::at(reg::kRccPllcfgr) = 8U | (336U << 6) | (0U << 16) | (1U << 22) | (7U << 24);
  reg::at(reg::kRccCr) |= reg::kCrPllon;
  wait = 0;
  while ((reg::at(reg::kRccCr) & reg::kCrPllrdy) == 0U) {
    if (++wait > 500000) return false;
  }
  reg::at(reg::kRccCfgr) = (0b101U << 10) | (0b100U << 13) | 2U;  // APB1 /4, APB2 /2, SYSCLK = PLL
  wait = 0;
  while (((reg::at(reg::kRccCfgr) >> 2) & 3U) != 2U) {
    if (++wait > 500000) return false;
  }
  return true;
}

// ---- the link: USART1 on PA9 (TX) / PA10 (RX), interrupt-driven rings ----
board::ByteRing<1024> g_rx;
board::ByteRing<4096> g_tx;
uint32_t g_rx_overruns = 0;

void usart_init() {
  reg::at(reg::kRccAhb1enr) |= 1U;       // GPIOA
  reg::at(reg::kRccApb2enr) |= 1U << 4;  // USART1
  volatile uint32_t& moder = reg::at(reg::kGpioA + reg::kGpioModer);
  moder = (moder & ~(0xFU << 18)) | (0xAU << 18);  // PA9, PA10: alternate function
  volatile uint32_t& afrh = reg::at(reg::kGpioA + reg::kGpioAfrh);
  afrh = (afrh & ~0xFF0U) | 0x770U;  // AF7: USART1
  // 84 MHz / (16 x 2 Mbaud) = 2.625: mantissa 2, fraction 10/16.
  reg::at(reg::kUsart1 + reg::kUsartBrr) = (kApb2Hz + kLinkBaud / 2U) / kLinkBaud;
  reg::at(reg::kUsart1 + reg::kUsartCr1) =
      reg::kUsartCr1Ue | reg::kUsartCr1Te | reg::kUsartCr1Re | reg::kUsartCr1Rxneie;
}

/// Bytes the tick writes to the transmitter itself at most (see start_tx).
constexpr std::size_t kTxPrimeBytes = 1024;

struct Platform {
  /// Primes the transmitter while it is free, then leaves the rest to the TX interrupt. On
  /// silicon that is a byte or two (TXE clears while a byte shifts out); QEMU 7.2's USART sends
  /// synchronously with TXE always set and raises no TXE interrupt (only RXNE), so there the
  /// tick sends everything (bounded). USART1's interrupt is masked meanwhile (BASEPRI): the ring
  /// keeps one consumer at a time.
  void start_tx() {
    const uintptr_t u = reg::kUsart1;
    asm volatile("msr basepri, %0" : : "r"(0x40U) : "memory");
    // The ring's bytes in place (at most two pieces: up to its end, then from its start), taken
    // in one go per piece: no atomic index update per byte.
    std::size_t budget = kTxPrimeBytes;
    for (int piece = 0; piece < 2 && budget > 0; ++piece) {
      const uint8_t* bytes = nullptr;
      const std::size_t n = std::min(g_tx.peek(bytes), budget);
      std::size_t sent = 0;
      while (sent < n && (reg::at(u + reg::kUsartSr) & reg::kUsartSrTxe) != 0U)
        reg::at(u + reg::kUsartDr) = bytes[sent++];
      g_tx.consume(sent);
      budget -= sent;
      if (sent < n || n == 0) break;
    }
    if (!g_tx.empty()) reg::at(u + reg::kUsartCr1) |= reg::kUsartCr1Txeie;  // the TX interrupt drains the rest
    asm volatile("msr basepri, %0" : : "r"(0U) : "memory");
  }
  uint32_t cycles() { return read_cycles(); }
  uint8_t cycle_source() { return g_cycle_source; }
};

#if defined(LUCID_FW_IO_PIL)
using Io = board::PilIo<Platform>;
constexpr board::Clocking kClocking = board::Clocking::kLockstep;
#else
using Io = fw::BenchIo<Platform>;
constexpr board::Clocking kClocking = board::Clocking::kFree;
#endif
using Runner = board::BoardRunner<Io, 1024, 4096>;

/// Storage for an object built in main() (after the clocks, with the boot's stream id), not by a
/// static constructor: no heap, and the interrupts are enabled only once it exists.
template <class T>
class Slot {
 public:
  template <class... A>
  T& emplace(A&&... a) {
    object_ = ::new (static_cast<void*>(storage_)) T(static_cast<A&&>(a)...);  // global placement: no allocator
    return *object_;
  }
  T& operator*() { return *object_; }
  T* get() { return object_; }

 private:
  alignas(T) unsigned char storage_[sizeof(T)];
  T* object_ = nullptr;
};

Slot<board::BoardLoop<float>> g_loop;
Io g_io{};
Slot<Runner> g_runner;
uint32_t g_real_us = 0;

/// Boots since RAM last lost its contents, in .noinit (stm32f405.ld): neither the startup code
/// nor a loader writes it, so it survives a warm reset (watchdog, brown-out, NVIC, QEMU's
/// system_reset); after a power-on it starts wherever SRAM came up.
__attribute__((section(".noinit"))) volatile uint32_t g_boot_count;

/// The boot's stream id: the RNG where there is one (not under QEMU), the cycle counter at boot
/// (DWT on silicon; under QEMU SysTick, which has not started yet: a constant) and the boot
/// count, mixed with a constant; never 0. The boot count is what tells a warm reset from the
/// stream before it where nothing else differs (QEMU: no RNG, no DWT).
uint32_t boot_stream_id() {
  g_boot_count = g_boot_count + 1U;
  uint32_t id = 0x6C756364U ^ (g_boot_count * 0x9E3779B9U);  // "lucd", the boot count (golden ratio)
  if (!g_emulated) {
    reg::at(reg::kRccAhb2enr) |= 1U << 6;  // RNG
    reg::at(reg::kRng + reg::kRngCr) = 1U << 2;
    for (int i = 0; i < 10000; ++i) {
      if ((reg::at(reg::kRng + reg::kRngSr) & 1U) != 0U) {
        id ^= reg::at(reg::kRng + reg::kRngDr);
        break;
      }
    }
  }
  id ^= read_cycles() * 2654435761U;
  return id | 1U;
}

/// SysTick every period: 33 600 cycles at 168 MHz (QEMU's virtual clock runs it at 168 MHz too).
void timer_init() {
  g_systick_load = kCyclesPerPeriod - 1U;
  *reinterpret_cast<volatile uint8_t*>(0xE000ED23U) = 0x80;  // SHPR3: SysTick's priority, below USART1's
  reg::at(reg::kSysTickLoad) = g_systick_load;
  reg::at(reg::kSysTickVal) = 0U;
  reg::at(reg::kSysTickCtrl) = 0x7U;  // enable, interrupt, CPU clock
}

}  // namespace

/// The independent watchdog: a core that stops completing ticks (a loop stuck in the tick, a
/// receive interrupt storm starving SysTick, a hard lock-up) resets the chip, and a reset chip
/// commands zero force (the DAC's reset level and `main`'s first act; the drive's enable needs a
/// pull-down meanwhile). Refreshed only at the end of a completed tick. The window, LSI / 8 and
/// a reload of 80, is 20 ms at the LSI's nominal 32 kHz and 13.6-37.6 ms over its 17-47 kHz
/// range: above the costliest tick measured (one that takes a CONFIG: 383 916 instructions under
/// QEMU, `scripts/bench firmware`, 2.3 ms before flash wait states and software double's cost
/// on silicon), near the host heartbeat's 20 ms. Not under QEMU (no IWDG there), so unverified
/// until run on silicon (docs/firmware.md's bring-up list).
constexpr uint32_t kIwdgPrescalerDiv8 = 1U;
constexpr uint32_t kIwdgReload = 80U;

/// In the reference manual's order (RM0090 §21.3; ST's HAL does the same): the start key first,
/// which also starts the LSI (the PVU/RVU flags clear only while it runs), then the prescaler
/// and reload, then a reload once the LSI domain has taken them (a few LSI periods, ~0.2 ms;
/// bounded at a few ms should the LSI never start: the watchdog then runs on the reset values,
/// LSI / 4 x 4096, about 0.5 s).
void watchdog_start() {
  if (g_emulated) return;
  reg::at(reg::kDbgmcuApb1Fz) |= reg::kDbgIwdgStop;  // a breakpoint does not reset the chip
  reg::at(reg::kIwdg + reg::kIwdgKr) = reg::kIwdgKeyStart;
  reg::at(reg::kIwdg + reg::kIwdgKr) = reg::kIwdgKeyUnlock;
  reg::at(reg::kIwdg + reg::kIwdgPr) = kIwdgPrescalerDiv8;
  reg::at(reg::kIwdg + reg::kIwdgRlr) = kIwdgReload;
  for (int i = 0; i < 100000 && (reg::at(reg::kIwdg + reg::kIwdgSr) & 0x3U) != 0U; ++i) {
    // PVU/RVU: the prescaler and reload are still on their way to the LSI domain
  }
  reg::at(reg::kIwdg + reg::kIwdgKr) = reg::kIwdgKeyReload;
}

void watchdog_refresh() {
  if (!g_emulated) reg::at(reg::kIwdg + reg::kIwdgKr) = reg::kIwdgKeyReload;
}

// ---- interrupts: USART1 above SysTick, so no received byte waits for a tick ----

extern "C" void USART1_IRQHandler() {
  const uintptr_t u = reg::kUsart1;
  const uint32_t sr = reg::at(u + reg::kUsartSr);
  if ((sr & (reg::kUsartSrRxne | reg::kUsartSrOre)) != 0U) {
    if (g_rx.size() == g_rx.kCapacity) {
      // Full: stop taking bytes until the tick has drained some (rx_resume). QEMU then holds
      // the byte back; a real UART overruns (ORE, counted) and the decoder resynchronises.
      reg::at(u + reg::kUsartCr1) &= ~reg::kUsartCr1Rxneie;
    } else {
      const auto byte = static_cast<uint8_t>(reg::at(u + reg::kUsartDr));  // clears RXNE and ORE
      if ((sr & reg::kUsartSrOre) != 0U) ++g_rx_overruns;
      (void)g_rx.push(byte);
    }
  }
  if ((reg::at(u + reg::kUsartCr1) & reg::kUsartCr1Txeie) != 0U && (sr & reg::kUsartSrTxe) != 0U) {
    uint8_t byte = 0;
    if (g_tx.pop(byte)) {
      reg::at(u + reg::kUsartDr) = byte;
    } else {
      reg::at(u + reg::kUsartCr1) &= ~reg::kUsartCr1Txeie;
    }
  }
}

extern "C" void SysTick_Handler() {
  ++g_periods;
  g_real_us += kPeriodUs;
  (void)(*g_runner).on_timer(g_real_us);
  if (g_rx.size() < g_rx.kCapacity) reg::at(reg::kUsart1 + reg::kUsartCr1) |= reg::kUsartCr1Rxneie;  // rx_resume
  watchdog_refresh();  // this tick completed
}

/// Every fault: the actuator to zero first, then out: QEMU exits with code 3 (semihosting), a
/// real chip resets (its DAC resets to the zero-force level).
extern "C" void fault_handler() {
  g_io.safe();
  if (g_emulated) semihost_exit(3);
  reg::at(reg::kScbAircr) = reg::kAircrSysReset;
  for (;;) {
  }
}

int main() {
  g_io.safe_early();  // the actuator at zero force before anything else
  if (!clock_init()) {
    g_io.safe_early();  // no crystal or no PLL: never run the loop at a clock it was not timed for
    for (;;) asm volatile("wfi");
  }
  cycles_init();
  g_io.init(g_emulated);
  board::Identity id{};
  id.firmware_build = kFirmwareBuild;
  id.stream_id = boot_stream_id();
  id.loop_rate_hz = static_cast<float>(kLoopRateHz);
  id.pil = kClocking == board::Clocking::kLockstep;
  board::BoardLoop<float>& loop = g_loop.emplace(id);
  loop.set_cycle_counter(&read_cycles);  // STATUS part_cycles_mean: the tick's cost by part
  g_runner.emplace(loop, g_io, g_rx, g_tx, kPeriodUs, kCyclesPerPeriod, kClocking);
  usart_init();
  watchdog_start();  // after the set-up, before the first tick: from here a stalled loop resets
  timer_init();
  reg::enable_irq(reg::kIrqUsart1, 0x40);
  for (;;) asm volatile("wfi");
}
