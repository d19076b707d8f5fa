// SPDX-License-Identifier: MIT
#pragma once
// The one configuration of a lucid process set. Every process reads the same TOML file(s)
// (config/bench.toml), so physical parameters are written once. Every key is registered in a
// ConfigSchema with its unit, range and help; unknown keys and bad values are errors that name
// the key, the value and what is allowed. Command-line options `--section.key VALUE` override
// the files. Setup-time only: this header throws lucid::ConfigError, never on a hot path.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace lucid {

/// Thrown at process setup for any bad option, file or value; main prints it and exits 2.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A config file is read only up to this size (1 MiB; bench.toml is a few KiB).
constexpr std::size_t kMaxConfigBytes = std::size_t{1} << 20U;

/// Robot-side cart (thesis §2.1, m_r).
struct RobotParams {
  double mass_kg = 16.0;                    ///< m_r, kg
  double viscous_friction_n_s_per_m = 0.0;  ///< b_r, viscous friction to ground, N·s/m
  double coulomb_friction_n = 0.0;          ///< F_c of F_c tanh(xd_r / v_c), plant only, N
  double coulomb_velocity_m_per_s = 1e-4;   ///< v_c, m/s
};

/// Human-side mass (thesis §2.1, m_h).
struct HumanParams {
  double mass_kg = 8.9;  ///< m_h, kg
};

/// The strap between them: f_i = K (x_r - x_h) + c (xd_r - xd_h).
struct CouplingParams {
  double stiffness_n_per_m = 10000.0;  ///< K, N/m
  double damping_n_s_per_m = 175.0;    ///< c, N·s/m
  std::string spring = "linear";       ///< strap shape: linear, cubic, quintic, log (estimator/spring.hpp)
  double spring_reference_m = 0.003;   ///< u0 of the nonlinear shapes: g(u0) = K u0, m
};

/// Linear motor driving the robot cart.
struct ActuatorParams {
  double force_limit_n = 250.0;      ///< symmetric saturation, N
  double bandwidth_hz = 0.0;         ///< 2nd-order actuator natural frequency, Hz; 0 = ideal
  double damping_ratio = 0.7;        ///< 2nd-order actuator damping ratio, 1
  double command_timeout_s = 0.002;  ///< no command for this long: the drive applies 0 N, s
};

/// The real-time loop of the interface board.
struct LoopParams {
  double rate_hz = 5000.0;        ///< control tick rate, Hz
  double stream_timeout_s = 0.5;  ///< a sample stream silent this long is dead (another may take over), s
};

/// Sensors of the bench (what the plant simulator emulates).
struct SensorParams {
  double imu_rate_hz = 400.0;                 ///< IMU output rate, Hz (accelerations)
  double encoder_resolution_m = 1e-6;         ///< position quantisation step, m
  double velocity_noise_m_per_s = 1e-3;       ///< velocity noise std, m/s
  double acceleration_noise_m_per_s2 = 0.05;  ///< IMU noise std, m/s^2
  double force_noise_n = 0.5;                 ///< load cell noise std, N
  double delay_s = 0.0;                       ///< measurement delay of every channel, s
  double position_delay_s = 0.0;              ///< extra delay of x_r, x_h, s
  double velocity_delay_s = 0.0;              ///< extra delay of xd_r, xd_h, s
  double acceleration_delay_s = 0.0;          ///< extra delay of xdd_r, xdd_h (IMUs), s
  double force_delay_s = 0.0;                 ///< extra delay of f_i (load cell), s
  bool load_cell_fitted = true;               ///< the bench has a load cell in the coupling
  bool human_sensors_fitted = true;           ///< x_h, xd_h, xdd_h are measured
};

/// Human force profile f_h(t) = offset + sum_k a_k sin(2 pi f_k t + phi_k).
struct HumanForceParams {
  double offset_n = 0.0;
  std::vector<double> amplitudes_n{30.0, 12.0, 5.0};
  std::vector<double> frequencies_hz{0.5, 1.3, 2.9};
  std::vector<double> phases_rad{M_PI_2, -M_PI_2, M_PI_2};  // zero-mean momentum: no drift
};

/// Plant simulator process.
struct PlantSimParams {
  int64_t seed = 1;                 ///< RNG seed of the sensor noise
  int64_t substeps = 4;             ///< RK4 sub-steps per tick
  double initial_force_n = 0.0;     ///< spring preload at t = 0, N
  double duration_s = 10.0;         ///< experiment length, s (0 = until stopped)
  double metrics_start_s = 0.5;     ///< force metrics skip the start (controller ramp-in), s
  std::string clock = "realtime";   ///< "realtime" or "lockstep"
  double lockstep_timeout_s = 0.5;  ///< lockstep: wait this long for a command, s
  double startup_timeout_s = 20.0;  ///< wait this long for the first command, s (0 = no wait)
};

/// Estimator process (bench model with a random-walk human force state).
struct EstimatorParams {
  std::string model = "bench_random_walk";
  /// Measurements the filter may use (names of sensor_sample_t fields); a row is used only
  /// when the sample also marks it valid and fresh.
  std::vector<std::string> measurements{"x_r", "xd_r", "xdd_r", "x_h", "xd_h", "xdd_h"};
  double position_std_m = 1e-6;                     ///< R: position measurement std, m
  double velocity_std_m_per_s = 1e-3;               ///< R: velocity measurement std, m/s
  double acceleration_std_m_per_s2 = 0.05;          ///< R: acceleration measurement std, m/s^2
  double force_std_n = 0.5;                         ///< R: load cell std, N
  double human_force_rate_std_n_per_s = 50.0;       ///< Q: random-walk intensity of f_h, N/sqrt(s)
  double acceleration_process_std_m_per_s2 = 0.02;  ///< Q: unmodelled acceleration, m/s^2 per sqrt(s)
  double initial_force_std_n = 50.0;                ///< P0: std of the initial human force, N
  double stale_after_s = 0.002;                     ///< input older than this is flagged stale, s
  double nis_gate_probability = 0.0;                ///< reject updates with NIS beyond this tail probability (0 = off)
  double measurement_delay_s = 0.0;                 ///< known delay of the measurements: compensated, s
  double position_delay_s = 0.0;                    ///< known extra delay of x_r, x_h: compensated per row, s
  double velocity_delay_s = 0.0;                    ///< ... of xd_r, xd_h, s
  double acceleration_delay_s = 0.0;                ///< ... of xdd_r, xdd_h, s
  double force_delay_s = 0.0;                       ///< ... of f_i, s
  // EKF models (bench_human_model, adaptive, nonlinear)
  std::string spring_model = "linear";           ///< the "nonlinear" model's spring shape
  double stiffness_scale_rate_std = 0.5;         ///< Q: random walk of the stiffness scale s, 1/sqrt(s)
  double damping_rate_std_n_s_per_m = 10.0;      ///< Q: random walk of the damping c, N s/m/sqrt(s)
  double offset_rate_std_n = 5.0;                ///< Q: random walk of the force offset, N/sqrt(s)
  double initial_scale_std = 0.5;                ///< P0 of s
  double initial_damping_std_n_s_per_m = 100.0;  ///< P0 of c
  double initial_offset_std_n = 10.0;            ///< P0 of f_0
  bool human_model = false;                      ///< also use the human-force model row in adaptive/nonlinear
  double human_model_offset_n = 0.0;             ///< f_h,model = offset + sum a sin(2 pi f t + phi)
  std::vector<double> human_model_amplitudes_n{30.0, 12.0, 5.0};
  std::vector<double> human_model_frequencies_hz{0.5, 1.3, 2.9};
  std::vector<double> human_model_phases_rad{M_PI_2, -M_PI_2, M_PI_2};
  double human_model_std_n = 2.0;  ///< R of the human-force model row, N
  // robot_force (thesis Appendix B: the robot alone, its actuator force estimated)
  double robot_force_jerk_std = 10.0;         ///< Q: m/s^3/sqrt(Hz)
  double robot_force_rate_std = 100.0;        ///< Q: N/s/sqrt(Hz)
  double robot_force_unmodelled_std_n = 5.0;  ///< std of the Newton pseudo-row (friction), N
};

/// Robot dynamics and noise fitted by `lucid calibrate` (attachment-agnostic model).
struct CalibrationParams {
  double effective_mass_kg = 16.0;                 ///< m of m xdd_r = f_r - f_i - b xd_r - F_c s_c - f_0, kg
  double viscous_n_s_per_m = 0.0;                  ///< b, N·s/m
  double coulomb_n = 0.0;                          ///< F_c, N
  double coulomb_velocity_m_per_s = 0.01;          ///< v_c of s_c = tanh(xd_r / v_c), m/s
  double force_offset_n = 0.0;                     ///< f_0: offset between the f_r and f_i sensors, N
  double position_std_m = 1e-5;                    ///< R, m
  double velocity_std_m_per_s = 0.01;              ///< R, m/s
  double acceleration_std_m_per_s2 = 0.5;          ///< R: fit residual / m, m/s^2
  double acceleration_process_std_m_per_s2 = 1.0;  ///< Q, (m/s^2)/sqrt(Hz)
  double force_jerk_std = 1e4;                     ///< Q of the f_i rate random walk, N/s^2/sqrt(Hz)
  double output_lead_s = 0.0;                      ///< the robot signals lag the force by this: predicted ahead, s
  bool strap_enabled = false;                      ///< use the fitted strap as a pseudo-measurement
  double strap_stiffness_n_per_m = 10000.0;        ///< fitted K, N/m
  double strap_damping_n_s_per_m = 0.0;            ///< fitted c, N·s/m
  double strap_offset_n = 0.0;                     ///< fitted offset (encoder and load-cell zero), N
  double strap_std_n = 10.0;                       ///< residual of the strap fit, N
  bool regression_enabled = false;                 ///< use the fitted regression as a pseudo-measurement
  bool regression_replaces_dynamics = true;        ///< ... instead of the acceleration row (it contains it)
  std::vector<double> regression_coefficients = std::vector<double>(11, 0.0);  ///< theta (agnostic_model.hpp terms)
  double regression_position_mean_m = 0.0;                                     ///< p = (x_r - mean) / scale
  double regression_position_scale_m = 1.0;
  double regression_position_min_m = -1e3;  ///< x_r is clamped to the training range
  double regression_position_max_m = 1e3;
  double regression_std_n = 10.0;   ///< residual of the regression fit, N
  double fit_residual_rms_n = 0.0;  ///< report: RMS residual of the dynamics fit, N
  int64_t fit_samples = 0;          ///< report: samples used by the fit
};

/// Controller process (thesis §2.2: FF + PI acceleration + PD force feedback).
struct ControllerParams {
  std::string mode = "full";                 ///< "disabled" (passive), "ff", "ff_acc" or "full"
  double kp_acc_kg = 0.0;                    ///< K_p,a, N/(m/s^2)
  double ki_acc_n_s_per_m = 300.0;           ///< K_i,a, N/(m/s)
  double kp_force = 8.0;                     ///< K_p,f, N/N
  double kd_force_s = 0.01;                  ///< K_d,f, N/(N/s)
  double slew_rate_n_per_s = 0.0;            ///< |df_r/dt| limit, N/s (0 = none)
  std::string signal_source = "estimate";    ///< accelerations/velocities: "estimate" or "sensor"
  double status_rate_hz = 10.0;              ///< controller_status_t rate, Hz
  bool autostart = false;                    ///< arm and run in `mode` once inputs are healthy (simulation)
  double mode_ramp_s = 0.05;                 ///< bumpless fade of a term on a mode change, s
  double fault_ramp_s = 0.02;                ///< a fault ramps the command to zero within this, s
  double max_sample_age_s = 0.001;           ///< older samples fault, s (0 = off, lockstep)
  int64_t max_seq_gap = 5;                   ///< more missing samples in a row fault
  int64_t max_estimate_age_ticks = 2;        ///< an estimate this many ticks behind the sample is still used
  double estimate_wait_s = 0.001;            ///< a sample waits this long for its estimate, s
  std::string on_estimate_loss = "degrade";  ///< "degrade" (FF+acc on sensors) or "stop"
  double recover_after_s = 0.0;    ///< degraded: healthy estimate this long -> force feedback back, s (0 = by request)
  double sample_timeout_s = 0.1;   ///< no sample this long while engaged -> FAULT, s
  double request_rate_hz = 20.0;   ///< sustained request rate; beyond it requests are dropped unread, Hz
  double request_burst = 10.0;     ///< requests allowed at once
  double max_estimate_n = 1000.0;  ///< plausibility: |f_i| of an estimate, N
  double max_estimate_step_n = 10.0;           ///< plausibility: |f_i| change per tick, N
  double max_estimate_rate_n_per_s = 20000.0;  ///< plausibility: |fd_i| of an estimate, N/s
  double max_speed_m_per_s = 10.0;             ///< plausibility: |velocity| of a sample or estimate, m/s
  double max_acceleration_m_per_s2 = 2000.0;   ///< plausibility: |acceleration| of a sample or estimate, m/s^2
};

/// Everything, in one struct; sections map to [robot], [human], ... in the TOML file.
struct SystemConfig {
  RobotParams robot;
  HumanParams human;
  CouplingParams coupling;
  ActuatorParams actuator;
  LoopParams loop;
  SensorParams sensors;
  HumanForceParams human_force;
  PlantSimParams plant_sim;
  EstimatorParams estimator;
  ControllerParams controller;
  CalibrationParams calibration;
};

/// The TOML type a key takes: a file that writes another (mass_kg = "3", mass_kg = [3.0],
/// model = 3) is an error naming file:line, key, value and this type.
enum class ConfigKind { kNumber, kInteger, kBoolean, kString, kNumberArray, kStringArray };

/// "a number", "an array of \"strings\"", ... (for error messages).
[[nodiscard]] std::string describe(ConfigKind kind);

/// One configurable value: its key, unit, help and how to parse and check it.
struct ConfigEntry {
  std::string key;   ///< "section.name"
  std::string unit;  ///< e.g. "kg", "" for none
  std::string help;
  std::string allowed;  ///< human-readable allowed range or set, for error messages
  /// Parses `inputs` (one string for scalars, one per element for arrays), checks and stores.
  /// Throws ConfigError with a message that does not yet name the key (the caller adds it).
  std::function<void(const std::vector<std::string>& inputs)> assign;
  std::function<std::string()> show;  ///< current value as TOML text
  ConfigKind kind = ConfigKind::kNumber;
};

/// The registry of every key of a SystemConfig (bound to one instance).
class ConfigSchema {
 public:
  explicit ConfigSchema(SystemConfig& config);

  [[nodiscard]] const std::vector<ConfigEntry>& entries() const { return entries_; }
  [[nodiscard]] const ConfigEntry* find(const std::string& key) const;

  /// Applies one TOML file. Unknown keys and bad values throw ConfigError naming file and key;
  /// so does a path that is not a readable regular file (a directory, /dev/null, /dev/zero,
  /// /proc/self/mem) or a file over kMaxConfigBytes.
  void apply_file(const std::string& path);
  /// Applies TOML text (for tests); `origin` names it in error messages.
  void apply_text(const std::string& text, const std::string& origin);
  /// Sets one key from a command-line string (array: "1,2,3" or "[1, 2, 3]").
  void apply_value(const std::string& key, const std::string& value, const std::string& origin);

  /// The whole configuration as TOML (what a run really used, for logs and run records).
  [[nodiscard]] std::string to_toml() const;

 private:
  std::vector<ConfigEntry> entries_;
  std::map<std::string, std::size_t> index_;
  void add(ConfigEntry entry);
};

/// Cross-field checks (e.g. the IMU rate may not exceed the loop rate, the estimator needs at
/// least one measurement) for every process. Throws ConfigError.
void validate(const SystemConfig& config);

/// Adds `--config FILE` (repeatable) and `--section.key VALUE` for every key of the given
/// sections to `app`. After app.parse(), call CliConfig::resolve().
class CliConfig {
 public:
  CliConfig(CLI::App& app, SystemConfig& config, const std::vector<std::string>& cli_sections);
  /// Files first (in the order given; config/bench.toml of the source tree when none is
  /// given and it exists), then command-line overrides, then validate(). Throws ConfigError.
  void resolve();
  /// Like resolve(), but starts from `base_toml` (e.g. the configuration a log was recorded
  /// with) instead of the default file; files given with --config and overrides still apply.
  void resolve_over(const std::string& base_toml, const std::string& base_origin);
  /// True when --config was given.
  [[nodiscard]] bool has_files() const { return !files_.empty(); }
  [[nodiscard]] const std::vector<std::string>& files_used() const { return files_used_; }
  [[nodiscard]] const ConfigSchema& schema() const { return schema_; }

 private:
  SystemConfig& config_;
  ConfigSchema schema_;
  std::vector<std::string> files_;
  std::vector<std::string> files_used_;
  std::map<std::string, std::string> overrides_;
  CLI::App& app_;
};

/// Every section name, in file order (processes accept all of them, so one file and one
/// set of `--section.key` overrides serve the whole process set).
[[nodiscard]] std::vector<std::string> all_sections();

/// Path of config/bench.toml in the source tree this binary was built from.
[[nodiscard]] std::string default_config_path();

}  // namespace lucid
