// SPDX-License-Identifier: MIT
// lucid tune: gains and stability of the transparency controller for a configuration.
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/config/config.hpp"
#include "lucid/controller/stability.hpp"

namespace lucid::tools {

namespace {

struct TuneOptions {
  SystemConfig config;
  std::unique_ptr<CliConfig> cli;
  std::string free;
  std::string output;
};

std::string margin_text(const controller::DiscreteVerdict& v) {
  char buf[256];
  if (!v.stable) return v.reason;
  std::snprintf(
      buf, sizeof buf, "rho %.6f, gain margin %s, phase margin %.1f deg at %.1f Hz, delay margin %s", v.spectral_radius,
      std::isfinite(v.gain_margin) ? (std::to_string(v.gain_margin).substr(0, 5) + "x").c_str() : "> 1000x",
      v.phase_margin_deg, v.crossover_hz,
      v.delay_margin_ticks >= 256 ? ">= 256 ticks" : (std::to_string(v.delay_margin_ticks) + " ticks").c_str());
  return buf;
}

int run_tune(TuneOptions& o) {
  o.cli->resolve();
  SystemConfig& c = o.config;
  if (!o.free.empty()) {
    const auto eq = o.free.find('=');
    if (eq == std::string::npos) throw ConfigError("--free: expected NAME=VALUE, got '" + o.free + "'");
    double value = 0.0;
    try {
      std::size_t used = 0;
      value = std::stod(o.free.substr(eq + 1), &used);
      if (used != o.free.size() - eq - 1) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      throw ConfigError("--free: '" + o.free.substr(eq + 1) + "' is not a number");
    }
    const auto t =
        controller::tune_critically_damped(c.robot.mass_kg, c.coupling.stiffness_n_per_m, o.free.substr(0, eq), value);
    if (!t.error.empty()) throw ConfigError("--free: " + t.error);
    c.controller.kp_acc_kg = t.gains.kp_acc_kg;
    c.controller.ki_acc_n_s_per_m = t.gains.ki_acc_n_s_per_m;
    c.controller.kp_force = t.gains.kp_force;
    c.controller.kd_force_s = t.gains.kd_force_s;
    std::printf("critically damped (thesis eq. 2.8, corrected) for m_r = %g kg, K = %g N/m, %s:\n", c.robot.mass_kg,
                c.coupling.stiffness_n_per_m, o.free.c_str());
    std::printf("  each feedback alone has a double root at %.4g rad/s\n", t.root_rad_per_s);
  }
  std::printf("gains: K_pa = %.6g kg, K_ia = %.6g N*s/m, K_pf = %.6g, K_df = %.6g s (m_ff = m_r = %g kg)\n",
              c.controller.kp_acc_kg, c.controller.ki_acc_n_s_per_m, c.controller.kp_force, c.controller.kd_force_s,
              c.robot.mass_kg);
  SystemConfig full = c;
  full.controller.mode = "full";
  const auto model = controller::loop_model(full);
  const auto cont = controller::continuous_verdict(model);
  std::printf("continuous (eq. 2.7b + strap damping): %.6g s^2 + %.6g s + %.6g: %s", cont.a2, cont.a1, cont.a0,
              cont.stable ? "stable (Routh-Hurwitz)" : ("UNSTABLE: " + cont.reason).c_str());
  if (cont.stable) {
    std::printf(", roots %.4g%+.4gi, %.4g%+.4gi; f_n %.3g Hz, zeta %.3g", cont.roots[0].real(), cont.roots[0].imag(),
                cont.roots[1].real(), cont.roots[1].imag(), cont.natural_hz, cont.damping_ratio);
  }
  std::printf("\n");
  const double one_tick =
      -(c.controller.kp_acc_kg + c.coupling.damping_n_s_per_m * c.controller.kd_force_s) / c.robot.mass_kg;
  std::printf("one-tick loop through the sampled acceleration: pole near %.3f (|.| < 1 needed)\n", one_tick);
  std::printf("discrete closed loop: dt %g s, delay %d ticks, actuator %s:\n", model.dt_s, model.delay_ticks,
              c.actuator.bandwidth_hz > 0 ? (std::to_string(c.actuator.bandwidth_hz) + " Hz").c_str() : "ideal");
  bool all_stable = cont.stable;
  for (const char* mode : {"ff", "ff_acc", "full"}) {
    SystemConfig m = c;
    m.controller.mode = mode;
    const auto v = controller::discrete_verdict(controller::loop_model(m));
    all_stable = all_stable && v.stable;
    std::printf("  %-6s %s: %s\n", mode, v.stable ? "stable  " : "UNSTABLE", margin_text(v).c_str());
  }
  if (!o.output.empty()) {
    std::ostringstream out;
    out << "# lucid tune" << (o.free.empty() ? "" : " --free " + o.free) << ": load with --config\n[controller]\n"
        << "kp_acc_kg = " << c.controller.kp_acc_kg << "\nki_acc_n_s_per_m = " << c.controller.ki_acc_n_s_per_m
        << "\nkp_force = " << c.controller.kp_force << "\nkd_force_s = " << c.controller.kd_force_s << "\n";
    write_text_file(o.output, out.str());
    std::printf("wrote %s\n", o.output.c_str());
  }
  return all_stable ? 0 : 1;
}

}  // namespace

Subcommand add_tune_command(CLI::App& parent) {
  auto o = std::make_shared<TuneOptions>();
  auto* app = parent.add_subcommand(
      "tune",
      "controller gains and stability: critically damped gains from one free gain (thesis eq. 2.8), the\n"
      "continuous verdict (eq. 2.7b, Routh-Hurwitz) and the discrete closed loop per mode (sample period,\n"
      "sensors.delay_s, actuator) with gain, phase and delay margins. Exit 1 if anything is unstable.");
  o->cli = std::make_unique<CliConfig>(
      *app, o->config,
      std::vector<std::string>{"robot", "human", "coupling", "actuator", "loop", "sensors", "controller"});
  app->add_option("--free", o->free,
                  "NAME=VALUE: tune from this gain (kp_force, kd_force_s, kp_acc_kg or ki_acc_n_s_per_m); "
                  "without it, check the configured gains");
  app->add_option("-o,--output", o->output, "write the gains as a [controller] TOML fragment");
  return {app, [o] { return run_tune(*o); }};
}

}  // namespace lucid::tools
