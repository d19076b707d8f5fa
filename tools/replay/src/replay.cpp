// SPDX-License-Identifier: MIT
#include "lucid/tools/replay.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <lucid/actuator_cmd_t.hpp>
#include <lucid/estimate_t.hpp>
#include <lucid/sensor_sample_t.hpp>

#include "lucid/controller/command_message.hpp"
#include "lucid/controller/setup.hpp"
#include "lucid/core/seq_tracker.hpp"
#include "lucid/core/stream_guard.hpp"
#include "lucid/estimator/node/estimate_stream.hpp"

namespace lucid::tools {

namespace {

// CSV columns of the sensor_sample_t fields (csv.hpp's aliases).
struct Column {
  const char* field;
  std::vector<std::string> names;
  int32_t bit;
};
const std::vector<Column>& sensor_columns() {
  static const std::vector<Column> c = {
      {"x_r", columns::kXr, sensor_sample_t::X_R},       {"xd_r", columns::kXdR, sensor_sample_t::XD_R},
      {"xdd_r", columns::kXddR, sensor_sample_t::XDD_R}, {"f_r", columns::kFr, sensor_sample_t::F_R},
      {"x_h", columns::kXh, sensor_sample_t::X_H},       {"xd_h", columns::kXdH, sensor_sample_t::XD_H},
      {"xdd_h", columns::kXddH, sensor_sample_t::XDD_H}, {"f_i", columns::kFi, sensor_sample_t::F_I},
  };
  return c;
}

double& sample_field(sensor_sample_t& s, std::size_t i) {
  double* const fields[] = {&s.x_r, &s.xd_r, &s.xdd_r, &s.f_r, &s.x_h, &s.xd_h, &s.xdd_h, &s.f_i};
  return *fields[i];
}

}  // namespace

struct LogReplayer::Impl {
  /// The replay's estimates and commands carry source_id 0: inert on a live set (the
  /// controller refuses such estimates, the drive's command gate such commands), even when
  /// republished onto the recorded channels.
  static constexpr int64_t kReplaySourceId = 0;

  Impl(const SystemConfig& c, ReplayOptions o) : config(c), options(std::move(o)), estimates(c, kReplaySourceId) {
    restart_supervisor();
    sensor_channel = options.input_prefix + "SENSOR";
    run_info_channel = options.input_prefix + "RUN_INFO";
    estimate_channel = options.output_prefix + options.input_prefix + "ESTIMATE";
    command_channel = options.output_prefix + options.input_prefix + "COMMAND";
    use_estimate_signals = c.controller.signal_source == "estimate";
    bounds = controller::plausibility(c.controller);
  }

  void restart_supervisor() {
    if (!options.controller) return;
    SystemConfig autostart = config;  // a replay, like a simulation, runs in controller.mode by itself
    autostart.controller.autostart = true;
    supervisor = std::make_unique<controller::Supervisor<double>>(controller::supervisor_config(autostart));
  }

  /// The estimate (already made by `estimates`) of a new sample, then the controller's
  /// answer; `timestamp_us` stamps the outputs.
  void emit(const sensor_sample_t& s, int64_t elapsed_ticks, int64_t timestamp_us, const EventSink& sink) {
    const estimate_t& estimate = estimates.estimate();
    ++stats.samples;
    if (sink) encode_to(sink, timestamp_us, estimate_channel, estimate);
    if (supervisor) {
      controller::TickInput<double> in =
          controller::tick_input(s, &estimate, 0, config.controller.max_estimate_age_ticks, use_estimate_signals, 0.0,
                                 std::max<int64_t>(0, elapsed_ticks - 1));
      controller::add_sample_checks(s, bounds, in);
      // The live controller refuses an implausible estimate; so does its replay.
      if (in.estimate == controller::EstimateHealth::kOk && !controller::plausible_estimate(estimate, bounds)) {
        in.estimate = controller::EstimateHealth::kImplausible;
      }
      const controller::TickOutput<double> o = supervisor->step(in);
      controller::fill_command(o, s, in.estimate != controller::EstimateHealth::kOk, command);
      command.utime = timestamp_us;
      command.stream_id = s.stream_id;
      command.source_id = kReplaySourceId;
      ++stats.commands;
      if (sink) encode_to(sink, timestamp_us, command_channel, command);
    }
  }

  template <class Msg>
  void encode_to(const EventSink& sink, int64_t ts, const std::string& channel, const Msg& m) {
    const int size = m.getEncodedSize();
    buffer.resize(static_cast<std::size_t>(size));
    (void)m.encode(buffer.data(), 0, size);
    if (sink) sink(ts, channel, buffer.data(), buffer.size());
  }

  SystemConfig config;
  ReplayOptions options;
  estimator::EstimateStream estimates;  ///< the same per-sample rules as lucid-estimator
  std::unique_ptr<controller::Supervisor<double>> supervisor;
  std::string sensor_channel, run_info_channel, estimate_channel, command_channel;
  bool use_estimate_signals = true;
  controller::Plausibility bounds{};  ///< the live controller's plausibility bounds, once
  SeqTracker seqs;                    ///< decode_only: the seqs seen
  int64_t lost_base = 0, duplicates_base = 0, out_of_order_base = 0;  ///< counted before stream restarts
  ReplayStats stats;
  actuator_cmd_t command{};
  std::vector<uint8_t> buffer;
};

LogReplayer::LogReplayer(const SystemConfig& config, ReplayOptions options)
    : impl_(std::make_unique<Impl>(config, std::move(options))) {}
LogReplayer::~LogReplayer() = default;

const ReplayStats& LogReplayer::stats() const {
  Impl& m = *impl_;
  if (!m.options.decode_only) {
    const StreamGuard& g = m.estimates.stream();
    m.stats.duplicates = m.duplicates_base + g.tracker().duplicates();
    m.stats.out_of_order = m.out_of_order_base + g.tracker().out_of_order();
    m.stats.lost = m.lost_base + g.tracker().lost();
    m.stats.refused = m.estimates.refused_total();
  }
  return m.stats;
}

void LogReplayer::process(const LogEvent& ev, const EventSink& sink) {
  Impl& m = *impl_;
  ++m.stats.events;
  if (sink && (m.options.copy_input || ev.channel == m.run_info_channel))
    sink(ev.timestamp_us, ev.channel, ev.bytes, ev.size);
  if (ev.channel != m.sensor_channel) return;
  sensor_sample_t s{};
  if (s.decode(ev.bytes, 0, static_cast<int>(ev.size)) < 0) {
    if (++m.stats.undecodable <= 5) {
      m.stats.problems.push_back("event " + std::to_string(ev.number) + " (byte " + std::to_string(ev.offset) +
                                 "): " + ev.channel + " does not decode as lucid.sensor_sample_t: skipped");
    }
    return;
  }
  if (m.options.decode_only) {
    const SeqTracker::Result r = m.seqs.observe(s.seq);
    if (r == SeqTracker::Result::kDuplicate) ++m.stats.duplicates;
    if (r == SeqTracker::Result::kOutOfOrder) ++m.stats.out_of_order;
    if (r == SeqTracker::Result::kFirst || r == SeqTracker::Result::kNext || r == SeqTracker::Result::kGap) {
      ++m.stats.samples;
    }
    m.stats.lost = m.seqs.lost();
    return;
  }
  // The logger's receive times are the clock, as the live estimator's were (a logger that
  // stalled longer than loop.stream_timeout_s can make the replay resync where live did not).
  // A repeated sample is answered again live; the replay has that answer already and emits
  // nothing.
  const SeqTracker before = m.estimates.stream().tracker();
  if (m.estimates.on_sample(s, ev.timestamp_us, ev.timestamp_us) != estimator::EstimateStream::Action::kNew) return;
  using V = StreamGuard::Verdict;
  const V v = m.estimates.last_verdict();
  // The seq gap as the live controller counts it (seq_gap_for), read before a restart resets the tracker.
  const int64_t seq_gap =
      seq_gap_for(v, m.estimates.stream().tracker().lost() - before.lost(), m.config.controller.max_seq_gap);
  if (v == V::kTakeover || v == V::kResync) {
    // The tracker starts again: keep what it counted (stats), and do what the live controller
    // does: a takeover is a new experiment (supervisor afresh), a resync a gap beyond any limit.
    m.lost_base += before.lost();
    m.duplicates_base += before.duplicates();
    m.out_of_order_base += before.out_of_order();
    ++m.stats.stream_restarts;
    if (v == V::kTakeover) m.restart_supervisor();
  }
  m.emit(s, 1 + seq_gap, ev.timestamp_us, sink);
}

CsvTable replay_csv(const CsvTable& in, SystemConfig c, bool controller, const std::string& origin,
                    std::vector<std::string>& notes) {
  const std::size_t it = in.require({"t"}, origin);
  (void)in.require({"x_r"}, origin);
  if (in.rows() < 2) throw ConfigError("replay: " + origin + " has fewer than 2 valid rows");
  const auto& time = in.data[it];
  std::vector<double> dts;
  dts.reserve(in.rows() - 1);
  for (std::size_t k = 1; k < in.rows(); ++k) dts.push_back(time[k] - time[k - 1]);
  std::nth_element(dts.begin(), dts.begin() + static_cast<std::ptrdiff_t>(dts.size() / 2), dts.end());
  const double dt = dts[dts.size() / 2];
  if (std::fabs(dt * c.loop.rate_hz - 1.0) > 1e-3) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s: median sample period %.6g s: loop.rate_hz %.6g -> %.6g Hz", origin.c_str(), dt,
                  c.loop.rate_hz, 1.0 / dt);
    notes.emplace_back(buf);
    c.loop.rate_hz = 1.0 / dt;
    validate(c);
  }
  std::vector<int> cols;
  for (const auto& col : sensor_columns()) cols.push_back(in.find(col.names));
  const int fresh_col = in.find({"fresh"});
  std::string unused;
  for (std::size_t i = 0; i < in.columns.size(); ++i) {
    const bool used = static_cast<int>(i) == fresh_col || i == it ||
                      std::find(cols.begin(), cols.end(), static_cast<int>(i)) != cols.end();
    if (!used) unused += (unused.empty() ? "" : ", ") + in.columns[i];
  }
  if (!unused.empty()) notes.push_back(origin + ": columns copied but not used by the estimator: " + unused);

  CsvTable out = in;
  const std::vector<std::string> added =
      controller ? std::vector<std::string>{"f_i_est", "var_f_i", "nis", "status", "f_r_cmd", "mode"}
                 : std::vector<std::string>{"f_i_est", "var_f_i", "nis", "status"};
  const std::size_t first_added = out.columns.size();
  for (const auto& name : added) {
    if (in.find({name}) >= 0) {
      std::string what = "replay: ";
      what.append(origin).append(" already has a column '").append(name).append("'");
      throw ConfigError(what);
    }
    out.columns.push_back(name);
    out.data.emplace_back(in.rows(), 0.0);
  }
  ReplayOptions o;
  o.controller = controller;
  o.copy_input = false;
  LogReplayer::Impl m(c, o);
  const EventSink none;  // the row's outputs are read from the replayer directly
  for (std::size_t k = 0; k < in.rows(); ++k) {
    sensor_sample_t s{};
    s.seq = static_cast<int64_t>(k);
    s.sample_utime = static_cast<int64_t>(std::llround(time[k] * 1e6));
    for (std::size_t i = 0; i < cols.size(); ++i) {
      const double v = cols[i] >= 0 ? in.data[static_cast<std::size_t>(cols[i])][k] : std::nan("");
      sample_field(s, i) = std::isfinite(v) ? v : 0.0;
      if (std::isfinite(v)) s.valid |= sensor_columns()[i].bit;
    }
    s.fresh =
        fresh_col >= 0 ? static_cast<int32_t>(in.data[static_cast<std::size_t>(fresh_col)][k]) & s.valid : s.valid;
    const int64_t elapsed = k == 0 ? 1 : std::max<int64_t>(1, std::llround((time[k] - time[k - 1]) / dt));
    const estimate_t& last = m.estimates.step(s, elapsed, s.sample_utime);
    m.emit(s, elapsed, s.sample_utime, none);
    const actuator_cmd_t& last_cmd = m.command;
    const bool ok = (last.status & estimate_t::STATUS_NOT_INITIALISED) == 0;
    out.data[first_added][k] = ok ? last.f_i : std::nan("");
    out.data[first_added + 1][k] = ok ? last.var_f_i : std::nan("");
    out.data[first_added + 2][k] = last.nis;
    out.data[first_added + 3][k] = last.status;
    if (controller) {
      out.data[first_added + 4][k] = last_cmd.f_r;
      out.data[first_added + 5][k] = last_cmd.mode;
    }
  }
  return out;
}

std::string replay_summary(const ReplayStats& st, double seconds) {
  char line[400];
  std::snprintf(line, sizeof line,
                "%lld events, %lld samples (%lld lost, %lld duplicates, %lld out of order, %lld undecodable, "
                "%lld refused), %lld commands in %.3f s: %.0f samples/s",
                static_cast<long long>(st.events), static_cast<long long>(st.samples), static_cast<long long>(st.lost),
                static_cast<long long>(st.duplicates), static_cast<long long>(st.out_of_order),
                static_cast<long long>(st.undecodable), static_cast<long long>(st.refused),
                static_cast<long long>(st.commands), seconds,
                static_cast<double>(st.samples) / std::max(seconds, 1e-9));
  return line;
}

}  // namespace lucid::tools
