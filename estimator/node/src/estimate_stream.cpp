// SPDX-License-Identifier: MIT
#include "lucid/estimator/node/estimate_stream.hpp"

#include <cmath>

#include "lucid/common/bus.hpp"
#include "lucid/estimator/estimate_message.hpp"

namespace lucid::estimator {

EstimateStream::EstimateStream(const SystemConfig& config, int64_t source_id)
    : estimator_(make_estimator(config)),
      stale_after_us_(seconds_to_us(config.estimator.stale_after_s)),
      source_id_(source_id),
      stream_(StreamGuardConfig{config.loop.rate_hz, kJumpMarginTicks, seconds_to_us(config.loop.stream_timeout_s)}) {}

EstimateStream::Action EstimateStream::on_sample(const sensor_sample_t& s, int64_t now_us, int64_t utime) {
  using V = StreamGuard::Verdict;
  const V seen = stream_.observe(s.stream_id, s.seq, now_us);
  verdict_ = seen;
  switch (seen) {
    case V::kInvalid:
    case V::kFutureSeq:
    case V::kForeign:     // counted by the guard
    case V::kOutOfOrder:  // counted by its tracker
      return Action::kNone;
    case V::kDuplicate:
      if (!have_last_ || last_.seq != s.seq) return Action::kNone;
      if (s.sample_utime != last_.sample_utime) {
        ++stats_.refused;  // another sample under a seq already answered: not a retry
        return Action::kNone;
      }
      last_.utime = utime;
      ++stats_.duplicates_answered;
      return Action::kRepeat;
    case V::kTakeover:
    case V::kResync:
      // The followed stream fell silent and a new one began (a restarted plant-sim or bridge),
      // or it went on elsewhere: the filter starts again.
      if (seen == V::kTakeover) ++stats_.stream_restarts;
      estimator_->restart();
      have_last_ = false;
      last_ = estimate_t{};
      break;
    default:
      break;
  }
  step(s, have_last_ ? s.seq - last_.seq : 1, utime);
  last_.stream_id = s.stream_id;
  return Action::kNew;
}

const estimate_t& EstimateStream::step(const sensor_sample_t& s, int64_t elapsed_ticks, int64_t utime) {
  const bool stale = have_last_ && s.sample_utime - last_.sample_utime > stale_after_us_;
  estimator_->step(core_sample(s), elapsed_ticks, out_);
  fill_estimate(out_, last_);
  if (stale) last_.status |= estimate_t::STATUS_STALE_INPUT;
  last_.sample_utime = s.sample_utime;
  last_.seq = s.seq;
  last_.stream_id = s.stream_id;
  last_.source_id = source_id_;
  last_.utime = utime;
  have_last_ = true;
  ++stats_.estimates;
  if (last_.status & estimate_t::STATUS_REJECTED_SAMPLE) ++stats_.rejected;
  if (last_.status & estimate_t::STATUS_STALE_INPUT) ++stats_.stale;
  return last_;
}

}  // namespace lucid::estimator
