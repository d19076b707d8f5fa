// SPDX-License-Identifier: MIT
// `lucid metrics LOG|CSV`: the numbers of a run, as a table and as JSON (flat keys, units in
// the names) for scripts.
//  - estimation: RMSE, MAE, bias, max |error| of an estimate channel against the ground truth
//    (sim_truth_t.f_i, else the load cell: sensor_sample_t.f_i where F_I is valid), matched by
//    seq, from --from-s on;
//  - transparency: RMS interaction and human force; with --passive LOG the ratio controlled /
//    passive RMS f_i (the demo's figure);
//  - sequence: per seq-carrying channel the samples, duplicates, lost and out-of-order seqs, and
//    the estimates and commands missing for SENSOR samples;
//  - latency: SENSOR -> COMMAND of the same seq on the logger's clock (one clock for both; it
//    includes the transport to the logger), percentiles, and deadline misses (> one loop period
//    of the log's recorded configuration, or --period-us). Time is seq x loop period.
// A CSV gets the estimation metrics: f_i_est against f_i_true, else the load cell f_i / f_int.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <lucid/sensor_sample_t.hpp>
#include <map>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>
#include "commands.hpp"

#include "lucid/analysis/run_stats.hpp"
#include "lucid/common/config.hpp"
#include "lucid/common/file_io.hpp"
#include "lucid/tools/csv.hpp"
#include "lucid/tools/decoded_log.hpp"
#include "lucid/tools/lcm_log.hpp"

namespace lucid::tools {

namespace {

using Accumulator = analysis::RunStats;
using analysis::in_window;
using analysis::percentile;

/// Ordered key/value output: the table (9 digits) and the JSON (every digit) hold the same values.
class Report {
 public:
  void number(const std::string& key, double v, bool integer = false) {
    char buf[64];
    if (std::isfinite(v)) {
      std::snprintf(buf, sizeof buf, integer ? "%.0f" : "%.9g", v);
      if (integer) {
        json_[key] = static_cast<int64_t>(std::llround(v));
      } else {
        json_[key] = v;
      }
    } else {
      std::snprintf(buf, sizeof buf, "null");
      json_[key] = nullptr;
    }
    table_.emplace_back(key, buf);
  }
  void text(const std::string& key, const std::string& v) {
    json_[key] = v;  // escaped by the writer: a path may hold quotes or backslashes
    table_.emplace_back(key, "\"" + v + "\"");
  }
  [[nodiscard]] std::string json() const { return json_.dump(2) + "\n"; }
  void print() const {
    for (const auto& [k, v] : table_) std::printf("  %-34s %s\n", k.c_str(), v.c_str());
  }

 private:
  std::vector<std::pair<std::string, std::string>> table_;
  nlohmann::ordered_json json_ = nlohmann::ordered_json::object();
};

struct SeqCount {
  int64_t events = 0, duplicates = 0, out_of_order = 0, first = 0, last = -1;
  std::map<int64_t, int> seen;
};

struct LogData {
  std::map<std::string, SeqCount> seqs;
  std::map<int64_t, double> truth_f_i, truth_f_h, load_cell, estimate, sensor_ts, command_ts, sample_time_s;
  bool sim_truth = false;
  double period_us = 0;
  std::vector<std::string> problems;
  LogDamage damage;
};

double period_from_record(const DecodedLogReader& r, const std::string& path) {
  const LcmMessage* info = r.run_info();
  if (info == nullptr) return 0;
  const LcmStruct* t = LcmTypeRegistry::embedded().by_name("lucid.run_info_t");
  SystemConfig c;
  ConfigSchema s(c);
  try {
    s.apply_text((*info)[static_cast<std::size_t>(t->field_index("config_toml"))].text.at(0), "RUN_INFO");
  } catch (const ConfigError& e) {
    std::fprintf(stderr,
                 "lucid metrics: %s: the RUN_INFO configuration is damaged or foreign (%s): its loop period "
                 "is not used\n",
                 path.c_str(), e.what());
    return 0;
  }
  return 1e6 / c.loop.rate_hz;
}

LogData read_log(const std::string& path, const std::string& prefix, const std::string& estimate_channel) {
  DecodedLogReader r(path, prefix);
  DecodedEvent e;
  LogData d;
  int64_t first_seq = -1;
  while (r.next(e)) {
    if (e.type->field_index("seq") < 0) continue;
    const auto seq = static_cast<int64_t>(field_value(e, "seq"));
    SeqCount& c = d.seqs[e.event.channel];
    ++c.events;
    if (c.seen.count(seq) > 0) {
      ++c.duplicates;
      continue;
    }
    if (seq < c.last) ++c.out_of_order;
    if (c.seen.empty()) c.first = seq;
    c.first = std::min(c.first, seq);
    c.last = std::max(c.last, seq);
    c.seen[seq] = 1;
    const std::string& ch = e.base_channel;
    if (e.event.channel == prefix + estimate_channel) d.estimate[seq] = field_value(e, "f_i");
    if (ch == "SENSOR") {
      d.sensor_ts[seq] = static_cast<double>(e.event.timestamp_us);
      if (first_seq < 0 || seq < first_seq) first_seq = seq;
      d.sample_time_s[seq] = 0.0;  // set below from the seq and the loop period
      if ((static_cast<int64_t>(field_value(e, "valid")) & sensor_sample_t::F_I) != 0)
        d.load_cell[seq] = field_value(e, "f_i");
    } else if (ch == "SIM_TRUTH") {
      d.sim_truth = true;
      d.truth_f_i[seq] = field_value(e, "f_i");
      d.truth_f_h[seq] = field_value(e, "f_h");
    } else if (ch == "COMMAND") {
      d.command_ts[seq] = static_cast<double>(e.event.timestamp_us);
    }
  }
  d.period_us = period_from_record(r, path);
  // Time of a sample: its seq on the loop clock (sample_utime is the producer's wall clock).
  const double period_s = (d.period_us > 0 ? d.period_us : 200.0) * 1e-6;
  for (auto& [seq, t] : d.sample_time_s) t = static_cast<double>(seq - first_seq) * period_s;
  d.problems = r.problems();
  d.damage = r.damage();
  return d;
}

double rms_force(const LogData& d, double from_s) {
  Accumulator a;
  for (const auto& [seq, f] : d.truth_f_i) {
    const auto t = d.sample_time_s.find(seq);
    if (t != d.sample_time_s.end() && in_window(t->second, from_s)) a.add(f);
  }
  return a.rms();
}

void estimation(Report& rep, const Accumulator& err, const std::string& truth) {
  rep.text("truth", truth);
  rep.number("estimate_samples", static_cast<double>(err.count()), true);
  rep.number("estimate_rmse_n", err.rms());
  rep.number("estimate_mae_n", err.mean_abs());
  rep.number("estimate_bias_n", err.mean());
  rep.number("estimate_max_abs_error_n", err.max_abs());
}

void damage_keys(Report& rep, const std::string& key, const LogDamage& d) {
  rep.number(key + "_bytes", static_cast<double>(d.file_bytes), true);
  rep.number(key + "_skipped_bytes", static_cast<double>(d.skipped_bytes), true);
  rep.number(key + "_lost_events", static_cast<double>(d.lost_events), true);
}

int metrics_log(const std::string& path, const std::string& prefix, const std::string& estimate_channel,
                const std::string& passive, double from_s, double period_us_arg, bool allow_damaged, Report& rep) {
  const LogData d = read_log(path, prefix, estimate_channel);
  for (const auto& p : d.problems) std::fprintf(stderr, "lucid metrics: %s\n", p.c_str());
  int damage_rc = check_damage("lucid metrics", path, d.damage, allow_damaged);
  rep.text("input", path);
  damage_keys(rep, "log", d.damage);
  rep.text("estimate_channel", prefix + estimate_channel);
  rep.number("from_s", from_s);
  // Estimation against the truth.
  const auto& truth = d.sim_truth ? d.truth_f_i : d.load_cell;
  Accumulator err;
  for (const auto& [seq, est] : d.estimate) {
    const auto t = truth.find(seq);
    const auto time = d.sample_time_s.find(seq);
    if (t == truth.end() || time == d.sample_time_s.end() || !in_window(time->second, from_s) || !std::isfinite(est))
      continue;
    err.add(est - t->second);
  }
  estimation(rep, err, d.sim_truth ? "sim_truth_t.f_i" : (d.load_cell.empty() ? "none" : "load cell (SENSOR f_i)"));
  // Transparency.
  if (d.sim_truth) {
    const double rms_fi = rms_force(d, from_s);
    Accumulator fh;
    for (const auto& [seq, f] : d.truth_f_h) {
      const auto t = d.sample_time_s.find(seq);
      if (t != d.sample_time_s.end() && in_window(t->second, from_s)) fh.add(f);
    }
    rep.number("rms_f_i_n", rms_fi);
    rep.number("rms_f_h_n", fh.rms());
    if (!passive.empty()) {
      const LogData p = read_log(passive, prefix, estimate_channel);
      for (const auto& problem : p.problems) std::fprintf(stderr, "lucid metrics: %s\n", problem.c_str());
      damage_rc = std::max(damage_rc, check_damage("lucid metrics", passive, p.damage, allow_damaged));
      damage_keys(rep, "passive_log", p.damage);
      const double rms_passive = rms_force(p, from_s);
      rep.number("passive_rms_f_i_n", rms_passive);
      rep.number("transparency_ratio", analysis::transparency_ratio(rms_fi, rms_passive));
    }
  }
  // Sequences.
  for (const auto& [channel, c] : d.seqs) {
    const std::string key = "seq_" + channel;
    const auto unique = static_cast<int64_t>(c.seen.size());
    rep.number(key + "_samples", static_cast<double>(unique), true);
    rep.number(key + "_lost", static_cast<double>(c.last - c.first + 1 - unique), true);
    rep.number(key + "_duplicates", static_cast<double>(c.duplicates), true);
    rep.number(key + "_out_of_order", static_cast<double>(c.out_of_order), true);
  }
  int64_t no_estimate = 0, no_command = 0;
  for (const auto& [seq, ts] : d.sensor_ts) {
    no_estimate += d.estimate.count(seq) == 0 ? 1 : 0;
    no_command += d.command_ts.count(seq) == 0 ? 1 : 0;
  }
  rep.number("samples_without_estimate", static_cast<double>(no_estimate), true);
  rep.number("samples_without_command", static_cast<double>(no_command), true);
  // Latency.
  std::vector<double> latency;
  for (const auto& [seq, ts] : d.command_ts) {
    const auto s = d.sensor_ts.find(seq);
    if (s != d.sensor_ts.end()) latency.push_back(ts - s->second);
  }
  const double period = period_us_arg > 0 ? period_us_arg : (d.period_us > 0 ? d.period_us : 200.0);
  rep.number("latency_samples", static_cast<double>(latency.size()), true);
  rep.number("latency_us_p50", percentile(latency, 50));
  rep.number("latency_us_p90", percentile(latency, 90));
  rep.number("latency_us_p99", percentile(latency, 99));
  rep.number("latency_us_max", latency.empty() ? std::nan("") : *std::max_element(latency.begin(), latency.end()));
  rep.number("deadline_us", period);
  rep.number("deadline_misses",
             static_cast<double>(std::count_if(latency.begin(), latency.end(), [&](double l) { return l > period; })),
             true);
  if (err.count() == 0 && latency.empty() && !d.sim_truth) {
    std::fprintf(stderr, "lucid metrics: %s: no estimate with a truth, no SIM_TRUTH and no commands\n", path.c_str());
    return 1;
  }
  return damage_rc;
}

int metrics_csv(const std::string& path, double from_s, Report& rep) {
  const CsvTable t = read_csv(path);
  for (const auto& p : t.problems) std::fprintf(stderr, "lucid metrics: %s\n", p.c_str());
  const auto& time = t.data[t.require({"t"}, path)];
  const auto& est = t.data[t.require({"f_i_est"}, path)];
  const int truth_col = t.find({"f_i_true"}) >= 0 ? t.find({"f_i_true"}) : t.find({"f_i", "f_int"});
  if (truth_col < 0) throw ConfigError("metrics: " + path + " has no truth column (f_i_true, f_i or f_int)");
  const auto& truth = t.data[static_cast<std::size_t>(truth_col)];
  Accumulator err;
  for (std::size_t k = 0; k < t.rows(); ++k) {
    if (!in_window(time[k] - time[0], from_s) || !std::isfinite(est[k]) || !std::isfinite(truth[k])) continue;
    err.add(est[k] - truth[k]);
  }
  rep.text("input", path);
  rep.number("from_s", from_s);
  rep.number("rows_skipped", static_cast<double>(t.skipped), true);
  rep.number("rows_time_outliers", static_cast<double>(t.outliers), true);
  estimation(rep, err, t.columns[static_cast<std::size_t>(truth_col)]);
  return err.count() > 0 ? 0 : 1;
}

}  // namespace

Subcommand add_metrics_command(CLI::App& parent) {
  auto* app = parent.add_subcommand("metrics", "estimation error, transparency, losses and latency of a log or CSV");
  struct Args {
    std::string input, passive, json, prefix, estimate_channel = "ESTIMATE";
    double from_s = 0.5, period_us = 0;
    bool allow_damaged = false;
  };
  auto a = std::make_shared<Args>();
  app->add_option("input", a->input, "LCM log, or CSV with t, f_i_est and f_i_true|f_i|f_int")
      ->required()
      ->check(CLI::ExistingFile);
  app->add_option("--passive", a->passive, "the same run with the robot passive: transparency ratio")
      ->check(CLI::ExistingFile);
  app->add_flag("--allow-damaged", a->allow_damaged, allow_damaged_help());
  app->add_option("--json", a->json, "also write the metrics as JSON to this file ('-': stdout only JSON)");
  app->add_option("--channel-prefix", a->prefix, "the run's channel prefix");
  app->add_option("--estimate-channel", a->estimate_channel, "estimate channel to score (e.g. REPLAY_ESTIMATE)")
      ->capture_default_str();
  app->add_option("--from-s", a->from_s, "score from this time after the first sample, s (the controller ramp-in)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app->add_option("--period-us", a->period_us, "deadline, us (default: the recorded loop period, else 200)")
      ->check(CLI::PositiveNumber);
  return {app, [a] {
            Report rep;
            const int rc = is_lcm_log(a->input) ? metrics_log(a->input, a->prefix, a->estimate_channel, a->passive,
                                                              a->from_s, a->period_us, a->allow_damaged, rep)
                                                : metrics_csv(a->input, a->from_s, rep);
            if (a->json == "-") {
              std::printf("%s", rep.json().c_str());
            } else {
              std::printf("lucid metrics:\n");
              rep.print();
              if (!a->json.empty()) {
                write_text_file(a->json, rep.json());
              }
            }
            return rc;
          }};
}

}  // namespace lucid::tools
