// SPDX-License-Identifier: MIT
#include "lucid/analysis/log_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <lucid/sensor_sample_t.hpp>

#include "lucid/analysis/run_stats.hpp"
#include "lucid/config/config.hpp"
#include "lucid/tools/decoded_log.hpp"

namespace lucid::analysis {

namespace {

using tools::DecodedLogReader;

constexpr double kDefaultPeriodUs = 200.0;  ///< the bench's 5 kHz loop, when the log does not say

/// The loop period of the log's recorded configuration, or 0 (and a problem) when unknown.
double period_from_record(const DecodedLogReader& r, const std::string& path, std::vector<std::string>& problems) {
  const tools::LcmMessage* info = r.run_info();
  if (info == nullptr) return 0;
  const tools::LcmStruct* t = tools::LcmTypeRegistry::embedded().by_name("lucid.run_info_t");
  SystemConfig c;
  ConfigSchema s(c);
  try {
    s.apply_text((*info)[static_cast<std::size_t>(t->field_index("config_toml"))].text.at(0), "RUN_INFO");
  } catch (const ConfigError& e) {
    problems.push_back(path + ": the RUN_INFO configuration is damaged or foreign (" + e.what() +
                       "): its loop period is not used");
    return 0;
  }
  return 1e6 / c.loop.rate_hz;
}

double rms_in_window(const std::map<int64_t, double>& values, const RunLog& d, double from_s) {
  RunStats a;
  for (const auto& [seq, f] : values) {
    const auto t = d.sample_time_s.find(seq);
    if (t != d.sample_time_s.end() && in_window(t->second, from_s)) a.add(f);
  }
  return a.rms();
}

void estimation(MetricsReport& rep, const RunStats& err, const std::string& truth) {
  rep.text("truth", truth);
  rep.number("estimate_samples", static_cast<double>(err.count()), true);
  rep.number("estimate_rmse_n", err.rms());
  rep.number("estimate_mae_n", err.mean_abs());
  rep.number("estimate_bias_n", err.mean());
  rep.number("estimate_max_abs_error_n", err.max_abs());
}

}  // namespace

void MetricsReport::number(const std::string& key, double v, bool integer) {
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

void MetricsReport::text(const std::string& key, const std::string& v) {
  json_[key] = v;  // escaped by the writer: a path may hold quotes or backslashes
  table_.emplace_back(key, "\"" + v + "\"");
}

void damage_keys(MetricsReport& rep, const std::string& key, const tools::LogDamage& d) {
  rep.number(key + "_bytes", static_cast<double>(d.file_bytes), true);
  rep.number(key + "_skipped_bytes", static_cast<double>(d.skipped_bytes), true);
  rep.number(key + "_lost_events", static_cast<double>(d.lost_events), true);
}

RunLog read_run_log(const std::string& path, const std::string& prefix, const std::string& estimate_channel) {
  DecodedLogReader r(path, prefix);
  tools::DecodedEvent e;
  RunLog d;
  d.path = path;
  d.estimate_channel = prefix + estimate_channel;
  int64_t first_seq = -1;
  while (r.next(e)) {
    if (e.type->field_index("seq") < 0) continue;
    const auto seq = static_cast<int64_t>(tools::field_value(e, "seq"));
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
    if (e.event.channel == d.estimate_channel) d.estimate[seq] = tools::field_value(e, "f_i");
    if (ch == "SENSOR") {
      d.sensor_ts_us[seq] = static_cast<double>(e.event.timestamp_us);
      if (first_seq < 0 || seq < first_seq) first_seq = seq;
      d.sample_time_s[seq] = 0.0;  // set below from the seq and the loop period
      if ((static_cast<int64_t>(tools::field_value(e, "valid")) & sensor_sample_t::F_I) != 0)
        d.load_cell[seq] = tools::field_value(e, "f_i");
    } else if (ch == "SIM_TRUTH") {
      d.sim_truth = true;
      d.truth_f_i[seq] = tools::field_value(e, "f_i");
      d.truth_f_h[seq] = tools::field_value(e, "f_h");
    } else if (ch == "COMMAND") {
      d.command_ts_us[seq] = static_cast<double>(e.event.timestamp_us);
    }
  }
  d.problems = r.problems();
  d.period_us = period_from_record(r, path, d.problems);
  // Time of a sample: its seq on the loop clock (sample_utime is the producer's timeline, not the loop's).
  const double period_s = (d.period_us > 0 ? d.period_us : kDefaultPeriodUs) * 1e-6;
  for (auto& [seq, t] : d.sample_time_s) t = static_cast<double>(seq - first_seq) * period_s;
  d.damage = r.damage();
  return d;
}

bool log_metrics(const RunLog& d, const RunLog* passive, const MetricsOptions& o, MetricsReport& rep) {
  rep.text("input", d.path);
  damage_keys(rep, "log", d.damage);
  rep.text("estimate_channel", d.estimate_channel);
  rep.number("from_s", o.from_s);
  // Estimation against the truth.
  const auto& truth = d.sim_truth ? d.truth_f_i : d.load_cell;
  RunStats err;
  for (const auto& [seq, est] : d.estimate) {
    const auto t = truth.find(seq);
    const auto time = d.sample_time_s.find(seq);
    if (t == truth.end() || time == d.sample_time_s.end() || !in_window(time->second, o.from_s) || !std::isfinite(est))
      continue;
    err.add(est - t->second);
  }
  estimation(rep, err, d.sim_truth ? "sim_truth_t.f_i" : (d.load_cell.empty() ? "none" : "load cell (SENSOR f_i)"));
  // Transparency.
  if (d.sim_truth) {
    const double rms_fi = rms_in_window(d.truth_f_i, d, o.from_s);
    rep.number("rms_f_i_n", rms_fi);
    rep.number("rms_f_h_n", rms_in_window(d.truth_f_h, d, o.from_s));
    if (passive != nullptr) {
      damage_keys(rep, "passive_log", passive->damage);
      const double rms_passive = rms_in_window(passive->truth_f_i, *passive, o.from_s);
      rep.number("passive_rms_f_i_n", rms_passive);
      rep.number("transparency_ratio", transparency_ratio(rms_fi, rms_passive));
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
  for (const auto& [seq, ts] : d.sensor_ts_us) {
    no_estimate += d.estimate.count(seq) == 0 ? 1 : 0;
    no_command += d.command_ts_us.count(seq) == 0 ? 1 : 0;
  }
  rep.number("samples_without_estimate", static_cast<double>(no_estimate), true);
  rep.number("samples_without_command", static_cast<double>(no_command), true);
  // Latency.
  std::vector<double> latency;
  for (const auto& [seq, ts] : d.command_ts_us) {
    const auto s = d.sensor_ts_us.find(seq);
    if (s != d.sensor_ts_us.end()) latency.push_back(ts - s->second);
  }
  const double period = o.period_us > 0 ? o.period_us : (d.period_us > 0 ? d.period_us : kDefaultPeriodUs);
  rep.number("latency_samples", static_cast<double>(latency.size()), true);
  rep.number("latency_us_p50", percentile(latency, 50));
  rep.number("latency_us_p90", percentile(latency, 90));
  rep.number("latency_us_p99", percentile(latency, 99));
  rep.number("latency_us_max", latency.empty() ? std::nan("") : *std::max_element(latency.begin(), latency.end()));
  rep.number("deadline_us", period);
  rep.number("deadline_misses",
             static_cast<double>(std::count_if(latency.begin(), latency.end(), [&](double l) { return l > period; })),
             true);
  return err.count() > 0 || !latency.empty() || d.sim_truth;
}

bool csv_metrics(const tools::CsvTable& t, const std::string& path, double from_s, MetricsReport& rep) {
  const auto& time = t.data[t.require({"t"}, path)];
  const auto& est = t.data[t.require({"f_i_est"}, path)];
  const int truth_col = t.find({"f_i_true"}) >= 0 ? t.find({"f_i_true"}) : t.find(tools::columns::kFi);
  if (truth_col < 0) throw ConfigError("metrics: " + path + " has no truth column (f_i_true, f_i or f_int)");
  const auto& truth = t.data[static_cast<std::size_t>(truth_col)];
  RunStats err;
  for (std::size_t k = 0; k < t.rows(); ++k) {
    if (!in_window(time[k] - time[0], from_s) || !std::isfinite(est[k]) || !std::isfinite(truth[k])) continue;
    err.add(est[k] - truth[k]);
  }
  rep.text("input", path);
  rep.number("from_s", from_s);
  rep.number("rows_skipped", static_cast<double>(t.skipped), true);
  rep.number("rows_time_outliers", static_cast<double>(t.outliers), true);
  estimation(rep, err, t.columns[static_cast<std::size_t>(truth_col)]);
  return err.count() > 0;
}

}  // namespace lucid::analysis
