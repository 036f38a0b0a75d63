#include "rallies/track/tracker.hpp"

#include <cmath>

#include "rallies/core/error.hpp"

namespace rallies::track {

BallTracker::BallTracker(physics::Environment env, TrackerConfig config)
    : ekf_(std::move(env), config.ekf), config_(config) {
  if (config_.max_gated < 1) throw Error("tracker: max_gated must be at least 1");
  if (config_.init_interval_s < 0) throw Error("tracker: init_interval_s must not be negative");
}

void BallTracker::reset() {
  state_ = TrackerState::Collecting;
  pending_.clear();
  gated_run_ = 0;
  any_ = false;
}

std::optional<BallEstimate> BallTracker::estimate() const {
  if (state_ != TrackerState::Tracking) return std::nullopt;
  return ekf_.estimate();
}

void BallTracker::startSegment(const Measurement& m) {
  state_ = TrackerState::Collecting;
  pending_.clear();
  pending_.push_back(m);
  gated_run_ = 0;
  ++segments_;
}

Accepted BallTracker::accept(const Measurement& m) {
  if (!std::isfinite(m.t_s) || !m.p_m.allFinite() || !m.cov_p_m2.allFinite())
    throw Error("tracker: a measurement that is not finite");
  if (any_ && m.t_s <= last_t_s_) throw Error("tracker: measurement times must increase");
  const bool gap = any_ && m.t_s - last_t_s_ > config_.max_gap_s;
  const bool first = !any_;
  any_ = true;
  last_t_s_ = m.t_s;
  if (first || gap) {
    startSegment(m);
    return first ? Accepted::Collected : Accepted::NewSegment;
  }
  if (state_ == TrackerState::Collecting) {
    pending_.push_back(m);
    // (1 ns of slack: times converted from whole microseconds, 17500e-6 - 7500e-6 < 0.01.)
    if (pending_.size() < 2 || m.t_s - pending_.front().t_s < config_.init_interval_s - 1e-9)
      return Accepted::Collected;
    const InitResult r = initialiseFilter(ekf_, pending_, config_.init);
    if (!r.ok) {
      // Start over from this measurement.
      pending_.assign(1, m);
      return Accepted::Collected;
    }
    pending_.clear();
    state_ = TrackerState::Tracking;
    return Accepted::Initialised;
  }
  UpdateResult u = ekf_.updatePosition(m.t_s, m.p_m, m.cov_p_m2);
  if (u == UpdateResult::Accepted) {
    if (m.v_mps) (void)ekf_.updateVelocity(m.t_s, *m.v_mps, m.cov_v_m2ps2);
    if (m.w_radps) (void)ekf_.updateSpin(m.t_s, *m.w_radps, m.cov_w_rad2ps2);
    gated_run_ = 0;
    pending_.clear();
    return Accepted::Updated;
  }
  // Gated (or bad): remember the run; enough of them in a row means a new flight began.
  pending_.push_back(m);
  if (++gated_run_ < config_.max_gated) return Accepted::Gated;
  std::vector<Measurement> run = std::move(pending_);
  startSegment(run.front());
  for (std::size_t i = 1; i < run.size(); ++i) pending_.push_back(run[i]);
  return Accepted::NewSegment;
}

}  // namespace rallies::track
