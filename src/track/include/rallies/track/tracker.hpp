#pragma once
// A ball tracker over a stream of 3D measurements: it collects the first measurements of a flight,
// initialises the EKF on them (Levenberg-Marquardt, then replay), filters the rest, and starts a
// new segment when the measurements stop fitting the flight (a racket hit: several measurements
// in a row fail the Mahalanobis gate) or after a gap. Accept-then-generate: accept() takes each
// measurement in time order; estimate() and the predictions read the current state.
#include <optional>
#include <vector>

#include "rallies/track/init.hpp"
#include "rallies/track/prediction.hpp"

namespace rallies::track {

struct TrackerConfig {
  EkfConfig ekf;
  InitConfig init;
  double init_interval_s = 0.010;  ///< measurements collected before initialising (at least 2)
  int max_gated = 3;               ///< this many gated measurements in a row start a new segment
  double max_gap_s = 0.05;         ///< a longer gap between measurements starts a new segment
};

enum class TrackerState : std::uint8_t {
  Collecting,  ///< gathering the initialisation measurements
  Tracking,    ///< the filter runs
};

/// What accept() did with a measurement.
enum class Accepted : std::uint8_t {
  Collected,    ///< kept for the initialisation
  Initialised,  ///< completed the initialisation
  Updated,      ///< filtered
  Gated,        ///< rejected by the gate (the segment goes on)
  NewSegment,   ///< started a new segment (this measurement is its first)
};

class BallTracker {
 public:
  explicit BallTracker(physics::Environment env = {}, TrackerConfig config = {});

  /// The next measurement (times increasing, position finite: Error otherwise).
  Accepted accept(const Measurement& m);
  void reset();

  [[nodiscard]] TrackerState state() const { return state_; }
  /// The current estimate, when tracking.
  [[nodiscard]] std::optional<BallEstimate> estimate() const;
  [[nodiscard]] int segments() const { return segments_; }  ///< started so far
  [[nodiscard]] const BallEkf& filter() const { return ekf_; }

 private:
  void startSegment(const Measurement& m);
  BallEkf ekf_;
  TrackerConfig config_;
  TrackerState state_ = TrackerState::Collecting;
  std::vector<Measurement> pending_;  ///< initialisation set, or the gated run
  int gated_run_ = 0;
  double last_t_s_ = 0;
  bool any_ = false;
  int segments_ = 0;
};

}  // namespace rallies::track
