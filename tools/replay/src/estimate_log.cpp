// SPDX-License-Identifier: MIT
#include "lucid/tools/estimate_log.hpp"

#include <cmath>
#include <lucid/sensor_sample_t.hpp>
#include <lucid/sim_truth_t.hpp>

#include "lucid/core/seq_tracker.hpp"
#include "lucid/estimator/any_estimator.hpp"

namespace lucid::tools {

LogEstimate estimate_log(const std::string& path, const SystemConfig& c, const std::string& prefix) {
  const auto est = estimator::make_estimator(c);
  LogReader log(path);
  LogEvent ev;
  LogEstimate r;
  CsvTable& t = r.table;
  t.columns = {"t",    "seq",   "x_r", "xd_r",    "xdd_r",   "f_r",     "x_h",
               "xd_h", "xdd_h", "f_i", "f_i_est", "var_f_i", "f_i_true"};
  t.data.assign(t.columns.size(), {});
  std::map<int64_t, double> truth;  // SIM_TRUTH f_i by seq
  std::vector<std::string> undecodable;
  SeqTracker seqs;
  estimator::AnyOutput out{};
  int64_t first_utime = 0, previous_seq = 0;
  const double nan = std::nan("");
  while (log.next(ev)) {
    const int len = static_cast<int>(ev.data.size());
    if (ev.channel == prefix + "SENSOR") {
      sensor_sample_t s{};
      if (s.decode(ev.data.data(), 0, len) < 0) {
        if (++r.undecodable <= kListedUndecodable) {
          undecodable.push_back("event " + std::to_string(ev.number) + " (byte " + std::to_string(ev.offset) +
                                "): SENSOR does not decode as lucid.sensor_sample_t (type fingerprint or length)");
        }
        continue;
      }
      const auto verdict = seqs.observe(s.seq);
      if (verdict == SeqTracker::Result::kDuplicate || verdict == SeqTracker::Result::kOutOfOrder) continue;
      if (t.rows() == 0) first_utime = s.sample_utime;
      const int64_t elapsed = t.rows() == 0 ? 1 : s.seq - previous_seq;
      previous_seq = s.seq;
      est->step({s.x_r, s.xd_r, s.xdd_r, s.f_r, s.x_h, s.xd_h, s.xdd_h, s.f_i, static_cast<uint32_t>(s.valid),
                 static_cast<uint32_t>(s.fresh)},
                elapsed, out);
      const auto valid = [&](int32_t bit, double v) { return (s.valid & bit) ? v : nan; };
      const double row[] = {static_cast<double>(s.sample_utime - first_utime) * 1e-6,
                            static_cast<double>(s.seq),
                            valid(sensor_sample_t::X_R, s.x_r),
                            valid(sensor_sample_t::XD_R, s.xd_r),
                            valid(sensor_sample_t::XDD_R, s.xdd_r),
                            valid(sensor_sample_t::F_R, s.f_r),
                            valid(sensor_sample_t::X_H, s.x_h),
                            valid(sensor_sample_t::XD_H, s.xd_h),
                            valid(sensor_sample_t::XDD_H, s.xdd_h),
                            valid(sensor_sample_t::F_I, s.f_i),
                            out.f_i,
                            out.var_f_i,
                            nan};
      for (std::size_t i = 0; i < t.columns.size(); ++i) t.data[i].push_back(row[i]);
      t.lines.push_back(static_cast<std::size_t>(ev.number));
    } else if (ev.channel == prefix + "SIM_TRUTH") {
      sim_truth_t tr{};
      if (tr.decode(ev.data.data(), 0, len) >= 0) truth[tr.seq] = tr.f_i;
    } else {
      ++r.other_channels[ev.channel];
    }
  }
  r.events = log.events();
  if (t.rows() == 0) {
    throw ConfigError("estimate: " + path + " has no decodable " + prefix + "SENSOR events (" +
                      std::to_string(r.events) + " events read)");
  }
  const std::size_t seq_column = 1;
  auto& truth_column = t.data.back();
  for (std::size_t k = 0; k < t.rows(); ++k) {
    const auto it = truth.find(static_cast<int64_t>(t.data[seq_column][k]));
    if (it != truth.end()) truth_column[k] = it->second;
  }
  r.lost = seqs.lost();
  r.duplicates = seqs.duplicates();
  r.problems = log.problems();
  r.problems.insert(r.problems.end(), undecodable.begin(), undecodable.end());
  r.damage = log.damage();
  return r;
}

}  // namespace lucid::tools
