// SPDX-License-Identifier: MIT
// The firmware check: the bench estimator and the controller supervisor + control law (the same
// header-only code as lucid-estimator and lucid-controller) over a fixed 10 000-step input, then
// the attachment-agnostic estimator (strap and regression rows on, so its tanh and polynomial
// run) over the same input, its configuration made on the target as the board makes it
// (agnostic::make_config in double, cast to float).
// Built for the Cortex-M4F (float, run under QEMU) and for the host (float and double) from
// this one source. The supervisor autostarts in FULL, faults on the injected Inf (step 7000)
// and is re-armed by requests at step 7500. Prints every 10th f_i and f_r as raw bits and an
// FNV-1a checksum over all of them; the target also prints instructions per step. No printf:
// only integer formatting, so no heap and no float formatting on the target.

#include <cstdint>
#include <cstring>
#include <limits>
#include <new>

#include "lucid/controller/supervisor.hpp"
#include "lucid/estimator/agnostic_config.hpp"
#include "lucid/estimator/bench_estimator.hpp"
#include "platform.hpp"
#ifndef LUCID_FW_TARGET
#include <cstdio>
#endif

#ifndef LUCID_FW_SCALAR
#error "define LUCID_FW_SCALAR (float or double)"
#endif
using fw_real = LUCID_FW_SCALAR;
#include "fw_input.hpp"

namespace {

namespace bench = lucid::estimator::bench;
namespace agn = lucid::estimator::agnostic;
namespace ctl = lucid::controller;

constexpr int kRearmStep = 7500;

void write_hex(uint64_t v, int digits) {
  char buf[17];
  for (int i = digits - 1; i >= 0; --i) {
    buf[i] = "0123456789abcdef"[v & 0xFU];
    v >>= 4U;
  }
  buf[digits] = '\0';
  fw::write(buf);
}

void write_dec(uint64_t v) {
  char buf[21];
  int i = 20;
  buf[i] = '\0';
  do {
    buf[--i] = static_cast<char>('0' + v % 10U);
    v /= 10U;
  } while (v != 0U);
  fw::write(buf + i);
}

uint64_t bits_of(fw_real v) {
  if constexpr (sizeof(fw_real) == 4) {
    uint32_t b;
    std::memcpy(&b, &v, 4);
    return b;
  } else {
    uint64_t b;
    std::memcpy(&b, &v, 8);
    return b;
  }
}

bench::Config<fw_real> make_config() {
  bench::Config<fw_real> c{};
  c.physical = {fw_input::kPhysical[0], fw_input::kPhysical[1], fw_input::kPhysical[2], fw_input::kPhysical[3],
                fw_input::kPhysical[4]};
  for (int i = 0; i < bench::kStateSize; ++i) {
    for (int j = 0; j < bench::kStateSize; ++j) {
      c.model.a(i, j) = fw_input::kA[i * bench::kStateSize + j];
      c.model.q(i, j) = fw_input::kQ[i * bench::kStateSize + j];
    }
    c.model.b(i, 0) = fw_input::kB[i];
  }
  for (int i = 0; i < bench::kRowCount; ++i) {
    for (int j = 0; j < bench::kStateSize; ++j) c.model.c(i, j) = fw_input::kC[i * bench::kStateSize + j];
    for (int j = 0; j < bench::kRowCount; ++j) c.model.r(i, j) = fw_input::kR[i * bench::kRowCount + j];
    c.model.d(i, 0) = fw_input::kD[i];
  }
  c.model.rows = lucid::estimator::index_rows(c.model.r);  // at set-up, as every model factory does
  c.use_bits = fw_input::kUseBits;
  c.initial_position_std_m = fw_input::kInitial[0];
  c.initial_velocity_std_m_per_s = fw_input::kInitial[1];
  c.initial_force_std_n = fw_input::kInitial[2];
  for (auto& g : c.nis_gate_by_dof) g = fw_real(0);
  c.max_prediction_ticks = 11;
  c.output_lead_ticks = 0;
  c.limits = bench::Limits<fw_real>{};
  for (int& d : c.row_delay_ticks) d = 0;  // no per-row delays: the plain update
  c.delayed_c = c.model.c;
  c.history_gain.setZero();
  return c;
}

ctl::SupervisorConfig<fw_real> make_supervisor_config() {
  using fw_input::kGains;
  return {ctl::Gains<fw_real>{kGains[0], kGains[1], kGains[2], kGains[3], kGains[4]},
          fw_input::kStableModes,
          ctl::Limits<fw_real>{fw_input::kLimits[0], fw_input::kLimits[1]},
          fw_input::kTimes[0],
          fw_input::kTimes[1],
          fw_input::kTimes[2],
          fw_real(0),
          fw_input::kMaxSeqGap,
          ctl::OnEstimateLoss::kDegrade,
          true,
          ctl::Mode::kFull};
}

ctl::RequestIn<fw_real> request(ctl::RequestKind kind) {
  return {kind, 1, ctl::Mode::kFull, ctl::Gains<fw_real>{}, 0U, fw_real(0)};
}

void hash(uint64_t& checksum, uint64_t b) {
  for (unsigned i = 0; i < sizeof(fw_real); ++i) {
    checksum ^= (b >> (8U * i)) & 0xFFU;
    checksum *= 0x100000001b3ULL;
  }
}

/// A calibration like `lucid calibrate`'s for the simulated bench, every row in use.
agn::Config<fw_real> make_agnostic_config() {
  agn::Settings<double> s{};
  s.dynamics = {16.0, 4.0, 1.5, 0.01, 0.3};
  s.noise = {1e-5, 0.01, 0.5, 10.0, 8.0, 1.0, 1e4};
  s.strap = {true, 10000.0, 50.0, 0.5};
  s.regression = {};
  s.regression.enabled = true;
  s.regression.replaces_dynamics = false;
  const double coefficients[agn::kRegressionTerms] = {0.9, -15.0, -3.0, -1.2, 0.4, 0.5, -0.2, 0.05, 1.0, 0.5, 9000.0};
  for (int j = 0; j < agn::kRegressionTerms; ++j) s.regression.coefficient[j] = coefficients[j];
  s.regression.position_mean_m = 0.01;
  s.regression.position_scale_m = 0.05;
  s.regression.position_min_m = -0.2;
  s.regression.position_max_m = 0.2;
  s.loop_rate_hz = 5000.0;
  s.initial_force_std_n = 50.0;
  s.nis_gate_probability = 1e-4;
  s.output_lead_s = 4e-4;
  s.session_offset_std_n = 5.5;
  s.session_offset_dof = 4.0;  // the t prior, as the default calibration has it
  s.force_variance_scale = 2.5;
  s.tare = {false, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  s.offset = {true, 0.3, 5.0, 150.0, 30.0, 120.0};  // offset tracking on, as lucid calibrate writes it
  return agn::cast_config<fw_real>(agn::make_config<double>(s));
}

// Static storage: the estimator lives in .bss, not on the 128 KiB stack.
bench::Estimator<fw_real>* g_estimator = nullptr;
alignas(bench::Estimator<fw_real>) unsigned char g_storage[sizeof(bench::Estimator<fw_real>)];
agn::Estimator<fw_real>* g_agnostic = nullptr;
alignas(agn::Estimator<fw_real>) unsigned char g_agnostic_storage[sizeof(agn::Estimator<fw_real>)];
ctl::Supervisor<fw_real>* g_supervisor = nullptr;
alignas(ctl::Supervisor<fw_real>) unsigned char g_supervisor_storage[sizeof(ctl::Supervisor<fw_real>)];

// Each model's step behind a call the compiler may not inline into main(): what each costs
// then does not depend on how large main() has grown (GCC's inlining budget is per function;
// adding the third pass once moved the other two steps' cost by a third).
template <class Estimator, class Sample, class Output>
__attribute__((noinline)) void step_of(Estimator& e, const Sample& s, Output& out) {
  e.step(s, out);
}

}  // namespace

int main() {
  g_estimator = new (g_storage) bench::Estimator<fw_real>(make_config());
  g_supervisor = new (g_supervisor_storage) ctl::Supervisor<fw_real>(make_supervisor_config());
  uint64_t checksum = 0xcbf29ce484222325ULL;  // FNV-1a 64
  uint64_t cycles = 0, controller_cycles = 0;
  uint32_t rejected = 0, fault_ticks = 0, full_ticks = 0, accepted = 0;
  const bool counted = fw::counter_available();
  fw::write(sizeof(fw_real) == 4 ? "lucid firmware check: bench estimator + supervisor, float\n"
                                 : "lucid firmware check: bench estimator + supervisor, double\n");
  for (int k = 0; k < fw_input::kSteps; ++k) {
    const bench::Sample<fw_real> s{fw_input::kXr[k],    fw_input::kXdR[k],  fw_input::kXddR[k], fw_input::kFr[k],
                                   fw_input::kXh[k],    fw_input::kXdH[k],  fw_input::kXddH[k], fw_input::kFi[k],
                                   fw_input::kValid[k], fw_input::kFresh[k]};
    bench::Output<fw_real> out{};
    if (counted) fw::counter_start();
    step_of(*g_estimator, s, out);
    if (counted) cycles += fw::counter_read();
    if (out.status & lucid::estimate_status::kRejectedSample) ++rejected;
    if (k == kRearmStep) {  // the operator resets the fault and re-arms
      for (const auto kind : {ctl::RequestKind::kResetFault, ctl::RequestKind::kArm, ctl::RequestKind::kRun}) {
        accepted += g_supervisor->request(request(kind)).accepted ? 1U : 0U;
      }
    }
    ctl::TickInput<fw_real> in{};
    in.estimate_inputs = {out.xdd_h, out.xdd_r, out.xd_h, out.xd_r, out.f_i, out.fd_i, fw_real(0), fw_real(0)};
    in.sensor_inputs = {s.xdd_h, s.xdd_r, s.xd_h, s.xd_r, fw_real(0), fw_real(0), fw_real(0), fw_real(0)};
    in.sensor_signals_fitted = true;
    in.sample_age_s = fw_real(0);
    in.seq_gap = 0;
    in.estimate = ctl::estimate_health(out.status, 0, 2);
    if (counted) fw::counter_start();
    const ctl::TickOutput<fw_real> cmd = g_supervisor->step(in);
    if (counted) controller_cycles += fw::counter_read();
    fault_ticks += cmd.mode == ctl::Mode::kFault ? 1U : 0U;
    full_ticks += cmd.mode == ctl::Mode::kFull ? 1U : 0U;
    const uint64_t b = bits_of(out.f_i);
    const uint64_t fb = bits_of(cmd.command.f_r);
    hash(checksum, b);
    hash(checksum, fb);
#ifndef LUCID_FW_TARGET
    // Host only: decimal values for the float-vs-double comparison (not part of the bit check).
    std::printf("value %d %.17g %.17g\n", k, static_cast<double>(out.f_i), static_cast<double>(cmd.command.f_r));
#endif
    if (k % 10 == 0) {
      fw::write("f_i ");
      write_dec(static_cast<uint64_t>(k));
      fw::write(" ");
      write_hex(b, 2 * static_cast<int>(sizeof(fw_real)));
      fw::write(" f_r ");
      write_hex(fb, 2 * static_cast<int>(sizeof(fw_real)));
      fw::write("\n");
    }
  }
  fw::write("rejected ");
  write_dec(rejected);
  fw::write("\nsupervisor: full ");
  write_dec(full_ticks);
  fw::write(" fault ");
  write_dec(fault_ticks);
  fw::write(" requests accepted ");
  write_dec(accepted);
  fw::write("\nchecksum ");
  write_hex(checksum, 16);
  fw::write("\n");

  // The bench estimator again, as the board runs it: its covariance from the schedule once
  // the sensor pattern has made it periodic (Config::reuse_covariance).
  bench::Config<fw_real> reuse_config = make_config();
  reuse_config.reuse_covariance = true;
  g_estimator = new (g_storage) bench::Estimator<fw_real>(reuse_config);
  uint64_t schedule_checksum = 0xcbf29ce484222325ULL;
  uint64_t schedule_cycles = 0;
  for (int k = 0; k < fw_input::kSteps; ++k) {
    const bench::Sample<fw_real> s{fw_input::kXr[k],    fw_input::kXdR[k],  fw_input::kXddR[k], fw_input::kFr[k],
                                   fw_input::kXh[k],    fw_input::kXdH[k],  fw_input::kXddH[k], fw_input::kFi[k],
                                   fw_input::kValid[k], fw_input::kFresh[k]};
    bench::Output<fw_real> out{};
    if (counted) fw::counter_start();
    step_of(*g_estimator, s, out);
    if (counted) schedule_cycles += fw::counter_read();
    const uint64_t b = bits_of(out.f_i);
    const uint64_t vb = bits_of(out.var_f_i);
    hash(schedule_checksum, b);
    hash(schedule_checksum, vb);
#ifndef LUCID_FW_TARGET
    std::printf("schedule_value %d %.17g\n", k, static_cast<double>(out.f_i));
#endif
    if (k % 10 == 0) {
      fw::write("schedule f_i ");
      write_dec(static_cast<uint64_t>(k));
      fw::write(" ");
      write_hex(b, 2 * static_cast<int>(sizeof(fw_real)));
      fw::write("\n");
    }
  }
  fw::write("schedule reused ");
  write_dec(static_cast<uint64_t>(g_estimator->reused_covariance_ticks()));
  fw::write(" positions ");
  write_dec(static_cast<uint64_t>(g_estimator->schedule().size()));
  fw::write("\nschedule checksum ");
  write_hex(schedule_checksum, 16);
  fw::write("\n");

  // The agnostic estimator over the same input (a signal not valid and fresh is NaN, as the
  // board and the host's adapter feed it).
  g_agnostic = new (g_agnostic_storage) agn::Estimator<fw_real>(make_agnostic_config());
  uint64_t agnostic_checksum = 0xcbf29ce484222325ULL;
  uint64_t agnostic_cycles = 0;
  uint32_t agnostic_rejected = 0, agnostic_gated = 0;
  const fw_real nan = std::numeric_limits<fw_real>::quiet_NaN();
  for (int k = 0; k < fw_input::kSteps; ++k) {
    const uint32_t usable = fw_input::kValid[k] & fw_input::kFresh[k];
    const auto pick = [&](uint32_t bit, fw_real v) { return (usable & bit) != 0U ? v : nan; };
    namespace sb = lucid::sensor_bit;
    const agn::Sample<fw_real> s{
        pick(sb::kXr, fw_input::kXr[k]),     pick(sb::kXdR, fw_input::kXdR[k]),
        pick(sb::kXddR, fw_input::kXddR[k]), (fw_input::kValid[k] & sb::kFr) != 0U ? fw_input::kFr[k] : fw_real(0),
        pick(sb::kXh, fw_input::kXh[k]),     pick(sb::kXdH, fw_input::kXdH[k]),
        pick(sb::kXddH, fw_input::kXddH[k])};
    agn::Output<fw_real> out{};
    if (counted) fw::counter_start();
    step_of(*g_agnostic, s, out);
    if (counted) agnostic_cycles += fw::counter_read();
    agnostic_rejected += out.rejected ? 1U : 0U;
    agnostic_gated += out.gated ? 1U : 0U;
    const uint64_t b = bits_of(out.f_i);
    const uint64_t vb = bits_of(out.var_f_i);
    hash(agnostic_checksum, b);
    hash(agnostic_checksum, vb);
#ifndef LUCID_FW_TARGET
    std::printf("agnostic_value %d %.17g\n", k, static_cast<double>(out.f_i));
#endif
    if (k % 10 == 0) {
      fw::write("agnostic f_i ");
      write_dec(static_cast<uint64_t>(k));
      fw::write(" ");
      write_hex(b, 2 * static_cast<int>(sizeof(fw_real)));
      fw::write(" var ");
      write_hex(vb, 2 * static_cast<int>(sizeof(fw_real)));
      fw::write("\n");
    }
  }
  fw::write("agnostic rejected ");
  write_dec(agnostic_rejected);
  fw::write(" gated ");
  write_dec(agnostic_gated);
  fw::write("\nagnostic checksum ");
  write_hex(agnostic_checksum, 16);
  fw::write("\n");
#ifdef LUCID_FW_TARGET
  if (counted) {
    // SysTick counts QEMU's 168 MHz clock in virtual time, where -icount shift=0 makes one
    // instruction 1 ns: instructions = counts x 1000 / 168. Calibrated here on a loop of known
    // length (3 instructions x 10 000), so a QEMU that counts otherwise shows at once.
    fw::counter_start();
    const uint32_t before = fw::counter_read();
    asm volatile("mov r0, #10000\n1: nop\n subs r0, r0, #1\n bne 1b\n" ::: "r0", "cc");
    const uint32_t calibration = (fw::counter_read() - before) & 0x00FFFFFFU;
    fw::write("# calibration: 30000 instructions = ");
    write_dec(calibration);
    fw::write(" SysTick counts\n# instructions_per_step ");
    write_dec(cycles * 30000U / calibration / static_cast<uint64_t>(fw_input::kSteps));
    fw::write(" estimator, ");
    write_dec(controller_cycles * 30000U / calibration / static_cast<uint64_t>(fw_input::kSteps));
    fw::write(" supervisor + control law, ");
    write_dec(agnostic_cycles * 30000U / calibration / static_cast<uint64_t>(fw_input::kSteps));
    fw::write(" agnostic estimator, ");
    write_dec(schedule_cycles * 30000U / calibration / static_cast<uint64_t>(fw_input::kSteps));
    fw::write(" estimator with its covariance schedule\n");
  }
#else
  (void)counted;
  (void)cycles;
  (void)controller_cycles;
  (void)agnostic_cycles;
  (void)schedule_cycles;
#endif
  return 0;
}
