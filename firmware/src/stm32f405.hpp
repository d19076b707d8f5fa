// SPDX-License-Identifier: MIT
#pragma once
// The STM32F405's registers the board firmware touches (RM0090), as addresses: no vendor
// headers, nothing but what is used. What QEMU's netduinoplus2 models is noted where it matters
// (../docs/firmware.md): USART, TIM2-5, ADC, SPI, SysTick and NVIC are modelled; RCC, GPIO,
// DMA, DAC, RNG and DWT are not (reads give 0, writes are ignored).
#include <cstdint>

namespace fw::reg {

[[nodiscard]] inline volatile uint32_t& at(uintptr_t address) { return *reinterpret_cast<volatile uint32_t*>(address); }

// ---- Cortex-M4 core ----
constexpr uintptr_t kSysTickCtrl = 0xE000E010, kSysTickLoad = 0xE000E014, kSysTickVal = 0xE000E018;
constexpr uintptr_t kNvicIser = 0xE000E100;  ///< + 4 per 32 interrupts
constexpr uintptr_t kNvicIpr = 0xE000E400;   ///< one byte per interrupt
constexpr uintptr_t kScbAircr = 0xE000ED0C;
constexpr uint32_t kAircrSysReset = 0x05FA0004U;  ///< VECTKEY | SYSRESETREQ
constexpr uintptr_t kDemcr = 0xE000EDFC;
constexpr uint32_t kDemcrTrcena = 1U << 24;
constexpr uintptr_t kDwtCtrl = 0xE0001000, kDwtCyccnt = 0xE0001004;

// ---- RCC (not modelled by QEMU: every register reads 0) ----
constexpr uintptr_t kRcc = 0x40023800;
constexpr uintptr_t kRccCr = kRcc + 0x00, kRccPllcfgr = kRcc + 0x04, kRccCfgr = kRcc + 0x08;
constexpr uintptr_t kRccAhb1enr = kRcc + 0x30, kRccAhb2enr = kRcc + 0x34, kRccApb1enr = kRcc + 0x40,
                    kRccApb2enr = kRcc + 0x44;
constexpr uint32_t kCrHsion = 1U << 0, kCrHseon = 1U << 16, kCrHserdy = 1U << 17, kCrPllon = 1U << 24,
                   kCrPllrdy = 1U << 25;
constexpr uintptr_t kFlashAcr = 0x40023C00;

// ---- peripherals ----
constexpr uintptr_t kTim2 = 0x40000000, kTim3 = 0x40000400, kTim4 = 0x40000800;
constexpr uintptr_t kTimCr1 = 0x00, kTimSmcr = 0x08, kTimDier = 0x0C, kTimSr = 0x10, kTimEgr = 0x14, kTimCcmr1 = 0x18,
                    kTimCcer = 0x20, kTimCnt = 0x24, kTimPsc = 0x28, kTimArr = 0x2C;
constexpr uintptr_t kUsart1 = 0x40011000;
constexpr uintptr_t kUsartSr = 0x00, kUsartDr = 0x04, kUsartBrr = 0x08, kUsartCr1 = 0x0C;
constexpr uint32_t kUsartSrOre = 1U << 3, kUsartSrRxne = 1U << 5, kUsartSrTxe = 1U << 7;
constexpr uint32_t kUsartCr1Re = 1U << 2, kUsartCr1Te = 1U << 3, kUsartCr1Rxneie = 1U << 5, kUsartCr1Txeie = 1U << 7,
                   kUsartCr1Ue = 1U << 13;
constexpr uintptr_t kGpioA = 0x40020000, kGpioB = 0x40020400;
constexpr uintptr_t kGpioModer = 0x00, kGpioAfrl = 0x20, kGpioAfrh = 0x24;
constexpr uintptr_t kAdc1 = 0x40012000;
constexpr uintptr_t kAdcSr = 0x00, kAdcCr2 = 0x08, kAdcSqr3 = 0x34, kAdcDr = 0x4C;
constexpr uintptr_t kDac = 0x40007400;
constexpr uintptr_t kDacCr = 0x00, kDacDhr12r1 = 0x08;
constexpr uintptr_t kSpi1 = 0x40013000;
constexpr uintptr_t kSpiCr1 = 0x00, kSpiSr = 0x08, kSpiDr = 0x0C;
constexpr uintptr_t kRng = 0x50060800;
constexpr uintptr_t kRngCr = 0x00, kRngSr = 0x04, kRngDr = 0x08;
/// Independent watchdog (RM0090 §21): on the LSI RC (32 kHz nominal, 17-47 kHz), unstoppable
/// once started; QEMU does not model it.
constexpr uintptr_t kIwdg = 0x40003000;
constexpr uintptr_t kIwdgKr = 0x00, kIwdgPr = 0x04, kIwdgRlr = 0x08, kIwdgSr = 0x0C;
constexpr uint32_t kIwdgKeyUnlock = 0x5555U, kIwdgKeyReload = 0xAAAAU, kIwdgKeyStart = 0xCCCCU;
constexpr uintptr_t kDbgmcuApb1Fz = 0xE0042008;
constexpr uint32_t kDbgIwdgStop = 1U << 12;  ///< the IWDG halts while a debugger halts the core

// ---- interrupt numbers (RM0090 table 61) ----
constexpr int kIrqTim2 = 28;
constexpr int kIrqUsart1 = 37;

inline void enable_irq(int irq, uint8_t priority) {
  *reinterpret_cast<volatile uint8_t*>(kNvicIpr + static_cast<uintptr_t>(irq)) = priority;
  at(kNvicIser + 4U * static_cast<uintptr_t>(irq / 32)) = 1U << (static_cast<uint32_t>(irq) % 32U);
}

}  // namespace fw::reg
