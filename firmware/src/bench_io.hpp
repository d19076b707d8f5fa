// SPDX-License-Identifier: MIT
#pragma once
// The board's Io seam on the bench (board_runner.hpp): its own sensors and its drive.
//   x_r, x_h   quadrature encoders on TIM3 (PB4/PB5) and TIM4 (PB6/PB7), encoder mode 3 (x4);
//              the 16-bit counters are unwrapped every tick; velocities are the per-tick
//              difference through a first-order low-pass (kVelocityCutoffHz).
//   f_i        the load cell's amplifier on ADC1 IN0 (PA0): converted during the period, read at
//              the next tick (one tick of delay, stated in the sample's time).
//   xdd_r/h    two MPU-6000-class IMUs on SPI1 (PA5/PA6/PA7), chip selects PB0 (robot) and PB1
//              (human): the axis along the bench, 16 bit at +-2 g, read every kImuDecimation-th
//              tick (400 Hz at 5 kHz); each transfer is 3 bytes with a bounded wait; a timeout
//              marks that IMU invalid for the tick.
//   f_r        the drive's force command on DAC1 (PA4), 12 bit around mid-scale (zero force);
//              the applied force is taken as the commanded one (the drive has no force output).
// The scale factors below are this bench's; change them with the hardware. UNVERIFIED: compiled
// in CI, never run on silicon (QEMU models neither the DAC nor GPIO, and the encoder mode is not
// modelled); docs/firmware.md says what to check on the first real board. Portable C++ over
// memory-mapped registers: no heap, no exceptions.

#include <cstdint>

#include "lucid/board/board_loop.hpp"
#include "lucid/core/sensor_bits.hpp"
#include "stm32f405.hpp"

namespace fw {

struct BenchScales {
  float robot_counts_per_m = 4096.0F / 0.01F;  ///< encoder counts (x4) per metre of robot travel
  float human_counts_per_m = 4096.0F / 0.01F;
  float load_cell_n_per_count = 0.05F;  ///< ADC count -> N after the amplifier
  float load_cell_zero_counts = 2048.0F;
  float imu_m_per_s2_per_lsb = 9.80665F / 16384.0F;  ///< +-2 g full scale
  float dac_counts_per_n = 2047.0F / 200.0F;         ///< +-200 N over the DAC's half range
  float dac_zero_counts = 2048.0F;
  float dt_s = 1.0F / 5000.0F;
};

template <class Platform>
class BenchIo {
 public:
  static constexpr float kVelocityCutoffHz = 200.0F;
  static constexpr int kImuDecimation = 12;             ///< 5000 / 12 ~ 417 Hz
  static constexpr int kSpiWaitPolls = 200;             ///< a 3-byte transfer at 10.5 MHz takes ~2.3 us
  static constexpr uint8_t kImuAccelZHigh = 0x3F;       ///< the axis along the bench (ACCEL_ZOUT_H)
  static constexpr uint8_t kImuPowerManagement = 0x6B;  ///< PWR_MGMT_1

  Platform platform;
  BenchScales scales{};

  void init(bool emulated) {
    emulated_ = emulated;
    namespace r = reg;
    r::at(r::kRccAhb1enr) |= 0x3U;                                // GPIOA, GPIOB
    r::at(r::kRccApb1enr) |= (1U << 1) | (1U << 2) | (1U << 29);  // TIM3, TIM4, DAC
    r::at(r::kRccApb2enr) |= (1U << 8) | (1U << 12);              // ADC1, SPI1
    // PA0 analog (ADC), PA4 analog (DAC), PA5-7 AF5 (SPI1); PB0/PB1 outputs (chip selects, high),
    // PB4-7 AF2 (TIM3/TIM4 channels 1-2).
    volatile uint32_t& moder_a = r::at(r::kGpioA + r::kGpioModer);
    moder_a = (moder_a & ~0xFF03U) | 0x3U | (0x3U << 8) | (0x2AU << 10);
    volatile uint32_t& afrl_a = r::at(r::kGpioA + r::kGpioAfrl);
    afrl_a = (afrl_a & ~0xFFF00000U) | 0x55500000U;
    volatile uint32_t& moder_b = r::at(r::kGpioB + r::kGpioModer);
    moder_b = (moder_b & ~0xFF0FU) | 0x5U | (0xAAU << 8);
    volatile uint32_t& afrl_b = r::at(r::kGpioB + r::kGpioAfrl);
    afrl_b = (afrl_b & ~0xFFFF0000U) | 0x22220000U;
    r::at(r::kGpioB + 0x18) = 0x3U;  // BSRR: both chip selects high
    for (const uintptr_t t : {r::kTim3, r::kTim4}) {
      r::at(t + r::kTimSmcr) = 0x3U;      // encoder mode 3: both edges of both channels
      r::at(t + r::kTimCcmr1) = 0x0101U;  // CC1S = TI1, CC2S = TI2
      r::at(t + r::kTimCcer) = 0U;
      r::at(t + r::kTimArr) = 0xFFFFU;
      r::at(t + r::kTimCr1) = 1U;
    }
    r::at(r::kAdc1 + r::kAdcSqr3) = 0U;  // IN0
    r::at(r::kAdc1 + r::kAdcCr2) = 1U;   // ADON
    safe_early();
    // SPI1: master, mode 3, f_PCLK / 8 = 10.5 MHz, software slave management.
    r::at(r::kSpi1 + r::kSpiCr1) = (1U << 2) | (1U << 1) | 1U | (0b010U << 3) | (1U << 9) | (1U << 8) | (1U << 6);
    // Wake both IMUs (PWR_MGMT_1 = 0: out of sleep, internal clock); an IMU that does not
    // answer stays invalid.
    for (int which = 0; which < 2; ++which) (void)imu_transfer(which, kImuPowerManagement, 0x00U, nullptr);
    start_adc();
  }

  /// The drive's input at zero force from the first instruction on: the DAC's clock, its data
  /// register at mid-scale, then the output on (in that order: switched on first it would put out
  /// its reset value, 0 V = -200 N). Needs no PLL: main() calls it before the clock set-up, and
  /// again if that fails. Between reset and this the pin floats: the drive's enable needs a
  /// pull-down on the board (docs/firmware.md).
  void safe_early() {
    namespace r = reg;
    r::at(r::kRccAhb1enr) |= 0x1U;      // GPIOA
    r::at(r::kRccApb1enr) |= 1U << 29;  // DAC
    volatile uint32_t& moder_a = r::at(r::kGpioA + r::kGpioModer);
    moder_a |= 0x3U << 8;  // PA4 analog
    safe();
    r::at(r::kDac + r::kDacCr) = 1U;  // channel 1 on, output buffer on
  }

  /// Zero force at once: the DAC to mid-scale.
  void safe() { reg::at(reg::kDac + reg::kDacDhr12r1) = static_cast<uint32_t>(scales.dac_zero_counts); }

  bool read(lucid::board::BoardLoop<float>& /*loop*/, lucid::link::PilSensorPayload& out) {
    namespace bit = lucid::sensor_bit;
    lucid::link::SensorBlock& s = out.sensor;
    out.tick = 0;
    const float x_r = unwrap(reg::kTim3, robot_count_, robot_last16_) / scales.robot_counts_per_m;
    const float x_h = unwrap(reg::kTim4, human_count_, human_last16_) / scales.human_counts_per_m;
    const float a = alpha();
    if (have_position_) {
      xd_r_ += a * ((x_r - last_x_r_) / scales.dt_s - xd_r_);
      xd_h_ += a * ((x_h - last_x_h_) / scales.dt_s - xd_h_);
    }
    have_position_ = true;
    last_x_r_ = x_r;
    last_x_h_ = x_h;
    s.x_r = x_r;
    s.x_h = x_h;
    s.xd_r = xd_r_;
    s.xd_h = xd_h_;
    s.f_r = commanded_n_;
    uint32_t valid = bit::kXr | bit::kXh | bit::kXdR | bit::kXdH | bit::kFr;
    uint32_t fresh = valid;
    if ((reg::at(reg::kAdc1 + reg::kAdcSr) & 0x2U) != 0U) {  // EOC: last period's conversion
      f_i_ = (static_cast<float>(reg::at(reg::kAdc1 + reg::kAdcDr) & 0xFFFU) - scales.load_cell_zero_counts) *
             scales.load_cell_n_per_count;
      fresh |= bit::kFi;
      adc_missed_ = 0;
    } else if (adc_missed_ < kAdcMissedMax) {
      ++adc_missed_;
    }
    start_adc();
    s.f_i = f_i_;
    if (have_adc()) valid |= bit::kFi;  // valid only while conversions keep completing
    if (++imu_phase_ >= kImuDecimation) {
      imu_phase_ = 0;
      imu_ok_r_ = imu_read(0, xdd_r_);
      imu_ok_h_ = imu_read(1, xdd_h_);
      if (imu_ok_r_) fresh |= bit::kXddR;
      if (imu_ok_h_) fresh |= bit::kXddH;
    }
    if (imu_ok_r_) valid |= bit::kXddR;
    if (imu_ok_h_) valid |= bit::kXddH;
    s.xdd_r = xdd_r_;
    s.xdd_h = xdd_h_;
    s.valid = static_cast<uint16_t>(valid);
    s.fresh = static_cast<uint16_t>(fresh & valid);
    return true;
  }

  void actuate(float f_n) {
    float counts = scales.dac_zero_counts + f_n * scales.dac_counts_per_n;
    counts = counts < 0.0F ? 0.0F : counts > 4095.0F ? 4095.0F : counts;
    reg::at(reg::kDac + reg::kDacDhr12r1) = static_cast<uint32_t>(counts + 0.5F);
    commanded_n_ = (counts - scales.dac_zero_counts) / scales.dac_counts_per_n;  // what the DAC puts out
  }
  void transmit() { platform.start_tx(); }
  uint32_t cycles() { return platform.cycles(); }
  uint8_t cycle_source() { return platform.cycle_source(); }

 private:
  [[nodiscard]] float alpha() const {
    const float wc = 2.0F * 3.14159265F * kVelocityCutoffHz * scales.dt_s;
    return wc / (1.0F + wc);
  }

  static float unwrap(uintptr_t timer, int32_t& count, uint16_t& last16) {
    const auto now16 = static_cast<uint16_t>(reg::at(timer + reg::kTimCnt));
    count += static_cast<int16_t>(static_cast<uint16_t>(now16 - last16));
    last16 = now16;
    return static_cast<float>(count);
  }

  static void start_adc() { reg::at(reg::kAdc1 + reg::kAdcCr2) = 1U | (1U << 30); }  // ADON | SWSTART

  [[nodiscard]] bool have_adc() const { return adc_missed_ < kAdcMissedMax; }

  bool imu_read(int which, float& out) {
    uint8_t rx[3] = {};
    if (!imu_transfer(which, static_cast<uint8_t>(0x80U | kImuAccelZHigh), 0x00U, rx)) return false;
    const auto raw = static_cast<int16_t>(static_cast<uint16_t>((rx[1] << 8U) | rx[2]));
    out = static_cast<float>(raw) * scales.imu_m_per_s2_per_lsb;
    return true;
  }

  /// One 3-byte SPI transfer (register, two data bytes) with a bounded wait per byte; false on
  /// a timeout (or under QEMU, whose SPI has no IMU behind it).
  bool imu_transfer(int which, uint8_t reg_byte, uint8_t value, uint8_t* rx_out) {
    if (emulated_) return false;
    const uint32_t cs = which == 0 ? 1U : 2U;
    reg::at(reg::kGpioB + 0x18) = cs << 16U;  // chip select low
    uint8_t rx[3] = {};
    const uint8_t tx[3] = {reg_byte, value, 0};
    bool ok = true;
    for (int i = 0; i < 3 && ok; ++i) {
      reg::at(reg::kSpi1 + reg::kSpiDr) = tx[i];
      int polls = 0;
      while ((reg::at(reg::kSpi1 + reg::kSpiSr) & 1U) == 0U) {  // RXNE
        if (++polls > kSpiWaitPolls) {
          ok = false;
          break;
        }
      }
      if (ok) rx[i] = static_cast<uint8_t>(reg::at(reg::kSpi1 + reg::kSpiDr));
    }
    reg::at(reg::kGpioB + 0x18) = cs;  // chip select high
    if (ok && rx_out != nullptr) {
      for (int i = 0; i < 3; ++i) rx_out[i] = rx[i];
    }
    return ok;
  }

  bool emulated_ = false;
  int32_t robot_count_ = 0, human_count_ = 0;
  uint16_t robot_last16_ = 0, human_last16_ = 0;
  bool have_position_ = false;
  float last_x_r_ = 0.0F, last_x_h_ = 0.0F, xd_r_ = 0.0F, xd_h_ = 0.0F;
  float f_i_ = 0.0F, xdd_r_ = 0.0F, xdd_h_ = 0.0F;
  bool imu_ok_r_ = false, imu_ok_h_ = false;
  int imu_phase_ = 0;
  static constexpr int kAdcMissedMax = 10;  ///< conversions missed in a row before f_i is invalid
  int adc_missed_ = kAdcMissedMax;          ///< invalid until a first conversion completes
  float commanded_n_ = 0.0F;
};

}  // namespace fw
