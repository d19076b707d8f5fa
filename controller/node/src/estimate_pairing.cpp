// SPDX-License-Identifier: MIT
#include "lucid/controller/node/estimate_pairing.hpp"

#include <cmath>

#include "lucid/core/same_bits.hpp"

namespace lucid::controller {

namespace {

estimate_t no_estimate() {
  estimate_t e{};
  e.seq = -1;
  return e;
}

/// The measured values of two samples of one seq are the same (a retry, not a forgery).
bool same_sample(const sensor_sample_t& a, const sensor_sample_t& b) {
  const double va[] = {a.x_r, a.xd_r, a.xdd_r, a.f_r, a.x_h, a.xd_h, a.xdd_h, a.f_i};
  const double vb[] = {b.x_r, b.xd_r, b.xdd_r, b.f_r, b.x_h, b.xd_h, b.xdd_h, b.f_i};
  for (std::size_t i = 0; i < sizeof va / sizeof va[0]; ++i) {
    if (!same_bits(va[i], vb[i])) return false;
  }
  return a.sample_utime == b.sample_utime && a.valid == b.valid;
}

}  // namespace

EstimatePairing::EstimatePairing(const PairingConfig& c)
    : c_(c), samples_(kRing), estimates_ring_(kRing, no_estimate()) {}

void EstimatePairing::restart() {
  estimates_ = SeqTracker{};
  have_estimate_ = false;
  pending_ = false;
  estimate_lost_ = false;
  last_conflict_us_ = 0;
  due_count_ = due_next_ = 0;
}

EstimatePairing::Repeat EstimatePairing::on_repeated_sample(const sensor_sample_t& s) const {
  const StoredSample& stored = samples_[slot(s.seq)];
  return stored.sample.seq == s.seq && !same_sample(stored.sample, s) ? Repeat::kConflict : Repeat::kRetry;
}

void EstimatePairing::make_due(const StoredSample& stored, int64_t arrival_us) {
  if (due_next_ == due_count_) due_count_ = due_next_ = 0;
  if (due_count_ == due_.size()) {
    ++due_overflows_;  // not drained: fail safe, never answer with the wrong sample
    return;
  }
  due_[due_count_++] = Due{stored, arrival_us};
}

bool EstimatePairing::pop_due(Due& out) {
  if (due_next_ == due_count_) return false;
  out = due_[due_next_++];
  return true;
}

void EstimatePairing::on_new_sample(const sensor_sample_t& s, int64_t arrival_us, int64_t lateness_us,
                                    int64_t seq_gap) {
  if (pending_) {  // the previous sample is still waiting: answer it now, its estimate is late
    pending_ = false;
    estimate_lost_ = true;
    make_due(samples_[slot(pending_seq_)], pending_arrival_us_);  // copied before s may take its slot
  }
  StoredSample& stored = samples_[slot(s.seq)];
  stored.sample = s;
  stored.lateness_us = lateness_us;
  stored.seq_gap = seq_gap;
  const bool estimate_came_first =
      have_estimate_ && estimates_ring_[slot(s.seq)].seq == s.seq && estimates_.last() >= s.seq;
  // Answer now if its estimate came first, or if the estimator is not answering (do not wait).
  if (estimate_came_first || estimate_lost_ || c_.wait_us == 0) {
    make_due(stored, arrival_us);
  } else {
    pending_ = true;
    pending_seq_ = s.seq;
    pending_arrival_us_ = arrival_us;
    pending_deadline_us_ = arrival_us + c_.wait_us;
  }
}

void EstimatePairing::poll(int64_t now_us) {
  if (pending_ && now_us >= pending_deadline_us_) {
    pending_ = false;
    estimate_lost_ = true;  // until one catches up, do not wait again
    make_due(samples_[slot(pending_seq_)], pending_arrival_us_);
  }
}

bool EstimatePairing::steps_plausibly(const estimate_t& e) const {
  const bool healthy =
      (static_cast<uint32_t>(e.status) & (estimate_status::kDiverged | estimate_status::kNotInitialised)) == 0U;
  if (!healthy || !have_estimate_) return true;
  const int64_t ticks = e.seq - estimates_.last();
  if (ticks <= 0 || ticks > c_.jump_margin_ticks) return true;
  const estimate_t& prev = estimates_ring_[slot(estimates_.last())];
  return prev.seq != estimates_.last() ||
         std::fabs(e.f_i - prev.f_i) <= c_.bounds.max_estimate_step_n * static_cast<double>(ticks);
}

EstimatePairing::EstimateVerdict EstimatePairing::on_estimate(const estimate_t& e, int64_t stream_id,
                                                              int64_t newest_seq, int64_t arrival_us) {
  if (e.source_id == 0 || e.stream_id == 0 || e.seq < 0 || stream_id == 0 || e.stream_id != stream_id) {
    return EstimateVerdict::kRejected;  // not an estimate of the stream this controller follows
  }
  if (e.seq - newest_seq > c_.jump_margin_ticks) {  // both >= 0: no overflow
    return EstimateVerdict::kRejected;              // answers a sample far in the future: forged or corrupt
  }
  if (estimator_id_ != e.source_id) {
    // A restarted estimator (a new id) is accepted once the old one was silent for the sample
    // timeout; a second one while it lives is a conflict.
    if (estimator_id_ != 0 && arrival_us - last_estimate_us_ < c_.estimator_silent_us) {
      ++conflicts_;
      last_conflict_us_ = arrival_us;
      return EstimateVerdict::kConflict;  // a second estimator on this stream: never merged
    }
    estimator_id_ = e.source_id;
    estimates_ = SeqTracker{};
    have_estimate_ = false;
  }
  if (have_estimate_ && e.seq <= estimates_.last()) {
    const estimate_t& stored = estimates_ring_[slot(e.seq)];
    if (stored.seq == e.seq && stored.stream_id == e.stream_id && !same_bits(stored.f_i, e.f_i)) {
      ++conflicts_;  // two different estimates for one sample: a forger raced the estimator
      last_conflict_us_ = arrival_us;
      return EstimateVerdict::kConflict;
    }
    return e.seq == estimates_.last() ? EstimateVerdict::kNewestAgain : EstimateVerdict::kOld;
  }
  if (!plausible_estimate(e, c_.bounds) || !steps_plausibly(e)) {
    implausible_seq_ = e.seq;
    return EstimateVerdict::kImplausible;
  }
  static_cast<void>(estimates_.observe(e.seq));
  last_estimate_us_ = arrival_us;
  estimates_ring_[slot(e.seq)] = e;
  have_estimate_ = true;
  if (e.seq >= newest_seq) estimate_lost_ = false;  // caught up
  if (pending_ && pending_seq_ == e.seq) {
    pending_ = false;
    make_due(samples_[slot(e.seq)], arrival_us);
  }
  return EstimateVerdict::kStored;
}

const estimate_t* EstimatePairing::estimate_for(const sensor_sample_t& s, bool& mismatch) const {
  mismatch = false;
  if (!have_estimate_) return nullptr;
  const estimate_t* e = nullptr;
  const estimate_t& same = estimates_ring_[slot(s.seq)];
  if (same.seq == s.seq) {
    e = &same;
  } else if (estimates_.last() <= s.seq) {
    e = &estimates_ring_[slot(estimates_.last())];
  }
  if (e != nullptr && (e->stream_id != s.stream_id || (e->seq == s.seq && e->sample_utime != s.sample_utime))) {
    mismatch = true;
    return nullptr;
  }
  return e;
}

}  // namespace lucid::controller
