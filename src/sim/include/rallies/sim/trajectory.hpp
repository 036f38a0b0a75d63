#pragma once
// The ball's path through a rally: contact-free segments, each starting with the state just after
// a contact (table, net, floor, racket) or the launch, plus dense samples on a global time grid
// (1 ms by default). The state at any time is exact between contacts: it is integrated from the
// last stored state at or before that time with the flight model.
#include <cstddef>
#include <vector>

#include "rallies/physics/ball.hpp"
#include "rallies/physics/propagator.hpp"

namespace rallies::sim {

struct TrajectorySample {
  double t_s = 0;
  physics::BallState state;
};

struct TrajectorySegment {
  double t0_s = 0;           ///< start: launch or the time of a contact
  double t1_s = 0;           ///< end: the next contact or the end of the rally
  physics::BallState start;  ///< state at t0 (after the contact)
  physics::ContactType cause = physics::ContactType::Racket;  ///< contact that started it
  bool launch = false;           ///< the first segment (toss or cannon launch)
  std::size_t first_sample = 0;  ///< index of its first grid sample in samples()
  std::size_t sample_count = 0;  ///< grid samples with t0 < t <= t1 (t0 <= t for the first)
};

class BallTrajectory {
 public:
  BallTrajectory() = default;
  explicit BallTrajectory(physics::FlightParams flight, double sample_dt_s = 1e-3);

  /// Starts the trajectory (clears it) at `t_s`.
  void start(const physics::BallState& s, double t_s);
  /// Ends the current segment at `t_s` and starts a new one with the state after a contact.
  void contact(const physics::BallState& after, double t_s, physics::ContactType cause);
  /// Appends a grid sample (times must increase and lie in the current segment).
  void addSample(const physics::BallState& s, double t_s);
  /// Closes the last segment at `t_s`.
  void finish(double t_s);

  /// The state at `t_s` in [startTime, endTime]; at a contact time, the state after it. Throws
  /// Error outside.
  [[nodiscard]] physics::BallState stateAt(double t_s) const;

  [[nodiscard]] bool empty() const { return segments_.empty(); }
  [[nodiscard]] double startTime() const;
  [[nodiscard]] double endTime() const;
  [[nodiscard]] double sampleStep() const { return dt_s_; }
  [[nodiscard]] const std::vector<TrajectorySample>& samples() const { return samples_; }
  [[nodiscard]] const std::vector<TrajectorySegment>& segments() const { return segments_; }
  /// Index of the segment holding `t_s` (the later one at a contact time).
  [[nodiscard]] std::size_t segmentAt(double t_s) const;
  [[nodiscard]] const physics::FlightParams& flight() const { return flight_; }

 private:
  physics::FlightParams flight_;
  double dt_s_ = 1e-3;
  std::vector<TrajectorySegment> segments_;
  std::vector<TrajectorySample> samples_;
};

}  // namespace rallies::sim
