#include "rallies/sim/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "rallies/core/error.hpp"

namespace rallies::sim {

BallTrajectory::BallTrajectory(physics::FlightParams flight, double sample_dt_s)
    : flight_(flight), dt_s_(sample_dt_s) {
  if (!(sample_dt_s > 0 && sample_dt_s <= 1e-3 + 1e-15)) {
    throw Error("trajectory sample step must lie in (0, 1 ms]");
  }
}

void BallTrajectory::start(const physics::BallState& s, double t_s) {
  segments_.clear();
  samples_.clear();
  TrajectorySegment seg;
  seg.t0_s = t_s;
  seg.t1_s = t_s;
  seg.start = s;
  seg.launch = true;
  segments_.push_back(seg);
  // A start on the grid is also the grid sample there.
  const double k = std::round(t_s / dt_s_);
  if (std::abs(t_s - k * dt_s_) < 1e-12) addSample(s, t_s);
}

void BallTrajectory::contact(const physics::BallState& after, double t_s,
                             physics::ContactType cause) {
  if (segments_.empty()) throw Error("BallTrajectory::contact before start");
  if (t_s < segments_.back().t0_s) throw Error("BallTrajectory::contact: time goes backwards");
  segments_.back().t1_s = t_s;
  TrajectorySegment seg;
  seg.t0_s = t_s;
  seg.t1_s = t_s;
  seg.start = after;
  seg.cause = cause;
  seg.first_sample = samples_.size();
  segments_.push_back(seg);
}

void BallTrajectory::addSample(const physics::BallState& s, double t_s) {
  if (segments_.empty()) throw Error("BallTrajectory::addSample before start");
  auto& seg = segments_.back();
  if (!samples_.empty() && t_s <= samples_.back().t_s) {
    throw Error("BallTrajectory::addSample: times must increase");
  }
  if (t_s < seg.t0_s) throw Error("BallTrajectory::addSample: before the current segment");
  if (seg.sample_count == 0) seg.first_sample = samples_.size();
  samples_.push_back({t_s, s});
  ++seg.sample_count;
  seg.t1_s = std::max(seg.t1_s, t_s);
}

void BallTrajectory::finish(double t_s) {
  if (segments_.empty()) throw Error("BallTrajectory::finish before start");
  segments_.back().t1_s = std::max(segments_.back().t1_s, t_s);
}

double BallTrajectory::startTime() const {
  if (segments_.empty()) throw Error("empty trajectory");
  return segments_.front().t0_s;
}

double BallTrajectory::endTime() const {
  if (segments_.empty()) throw Error("empty trajectory");
  return segments_.back().t1_s;
}

std::size_t BallTrajectory::segmentAt(double t_s) const {
  // Last segment with t0 <= t.
  const auto it =
      std::upper_bound(segments_.begin(), segments_.end(), t_s,
                       [](double t, const TrajectorySegment& seg) { return t < seg.t0_s; });
  if (it == segments_.begin()) return 0;
  return static_cast<std::size_t>(it - segments_.begin()) - 1;
}

physics::BallState BallTrajectory::stateAt(double t_s) const {
  if (segments_.empty()) throw Error("stateAt on an empty trajectory");
  if (!(t_s >= startTime() - 1e-12 && t_s <= endTime() + 1e-12)) {
    std::ostringstream os;
    os << "stateAt(" << t_s << "): outside the trajectory [" << startTime() << ", " << endTime()
       << "] s";
    throw Error(os.str());
  }
  const TrajectorySegment& seg = segments_[segmentAt(t_s)];
  physics::BallState s = seg.start;
  double t = seg.t0_s;
  if (seg.sample_count > 0) {
    const auto first = samples_.begin() + static_cast<std::ptrdiff_t>(seg.first_sample);
    const auto last = first + static_cast<std::ptrdiff_t>(seg.sample_count);
    const auto it = std::upper_bound(
        first, last, t_s, [](double tt, const TrajectorySample& x) { return tt < x.t_s; });
    if (it != first) {
      const auto& sample = *(it - 1);
      if (sample.t_s >= t) {
        s = sample.state;
        t = sample.t_s;
      }
    }
  }
  // Contact-free flight from the last stored state, in steps no longer than the grid.
  const double remaining = t_s - t;
  if (remaining > 0) {
    const int steps = std::max(1, static_cast<int>(std::ceil(remaining / dt_s_ - 1e-9)));
    const double h = remaining / steps;
    for (int i = 0; i < steps; ++i) s = physics::rk4Step(flight_, s, h);
  }
  return s;
}

}  // namespace rallies::sim
